"""Scoring percepts against the renderer's truth (host side, NumPy).

Positions are in the observing robot's frame, metres. ``ball_metrics``: recall over
frames whose ball is at least half visible within ``max_range``, and the position error
relative to the true distance. ``line_metrics``: a detected floor segment within
``max_range`` matches a true field line when their directions differ by at most
``max_angle`` and its midpoint is at most ``max_offset`` from the true line (and within
the true segment's extent); chords of the centre circle (both ends within 0.1 m of
it) are counted apart. Corners: a detected corner within 0.15 m of a true one scores
its type.
"""

from __future__ import annotations

import numpy as np

from aibojax import field as fieldlib


def ball_metrics(found, position, true_ball, visible, max_range: float = 2.0) -> dict:
    """found (N,), position (N, 3), true_ball (N, 3), visible (N,) fraction."""
    found, position = np.asarray(found), np.asarray(position)
    true_ball, visible = np.asarray(true_ball), np.asarray(visible)
    dist = np.linalg.norm(true_ball[:, :2], axis=1)
    eligible = (visible >= 0.5) & (dist <= max_range)
    hit = eligible & found
    err = np.linalg.norm(position[:, :2] - true_ball[:, :2], axis=1) / np.maximum(dist, 1e-6)
    absent = visible <= 0
    return {
        "eligible": int(eligible.sum()),
        "recall": float(hit.sum() / max(eligible.sum(), 1)),
        "rel_error_median": float(np.median(err[hit])) if hit.any() else None,
        "rel_error_p95": float(np.percentile(err[hit], 95)) if hit.any() else None,
        "within_10pct": float((err[hit] <= 0.10).mean()) if hit.any() else None,
        "false_positive_rate": float((found & absent).sum() / max(absent.sum(), 1)),
    }


def _match_segment(seg: np.ndarray, truth: np.ndarray):
    """Best true segment for a detected one: (angle rad, offset m) or None."""
    a, b = seg
    d = b - a
    ang = np.arctan2(d[1], d[0])
    mid = (a + b) / 2
    best = None
    for p0, p1 in truth:
        e = p1 - p0
        length = np.linalg.norm(e)
        e = e / length
        rel = mid - p0
        t = rel @ e
        if not -0.1 <= t <= length + 0.1:
            continue
        dang = abs((ang - np.arctan2(e[1], e[0]) + np.pi / 2) % np.pi - np.pi / 2)
        off = abs(rel[0] * e[1] - rel[1] * e[0])
        # The nearest true line of a similar direction (not a crossing one).
        if dang <= 0.5 and (best is None or off < best[1]):
            best = (dang, off)
    return best


def line_metrics(
    lines,
    true_lines,
    robot_poses,
    true_corners,
    true_kind,
    max_range: float = 2.0,
    max_angle_deg: float = 5.0,
    max_offset: float = 0.05,
    f=fieldlib.DEFAULT_FIELD,
) -> dict:
    """lines: batched ``LinePercepts``; true_lines (N, L, 2, 2); robot_poses (N, 3) world
    poses (to recognise centre-circle chords); true_corners (N, K, 2), true_kind (N, K)."""
    ok = np.asarray(lines.ground_ok)
    ends = np.asarray(lines.ground_ends)
    matched = total = circle = 0
    angles, offsets = [], []
    corner_total = corner_right = 0
    for i in range(ok.shape[0]):
        x, y, yaw = np.asarray(robot_poses[i])
        rot = np.array([[np.cos(yaw), -np.sin(yaw)], [np.sin(yaw), np.cos(yaw)]])
        for s in np.flatnonzero(ok[i]):
            seg = ends[i, s]
            if np.linalg.norm(seg.mean(0)) > max_range:
                continue
            world = seg @ rot.T + np.array([x, y])
            if np.all(np.abs(np.linalg.norm(world, axis=1) - f.centre_circle_radius) < 0.1):
                circle += 1
                continue
            total += 1
            m = _match_segment(seg, np.asarray(true_lines[i]))
            if m is not None:
                angles.append(np.degrees(m[0]))
                offsets.append(m[1])
            if m is not None and np.degrees(m[0]) <= max_angle_deg and m[1] <= max_offset:
                matched += 1
        cv = np.asarray(lines.corner_valid[i])
        for c in np.flatnonzero(cv):
            p = np.asarray(lines.corner[i, c])
            if np.linalg.norm(p) > max_range:
                continue
            d = np.linalg.norm(np.asarray(true_corners[i]) - p, axis=1)
            k = int(np.argmin(d))
            if d[k] <= 0.15:
                corner_total += 1
                corner_right += int(
                    np.asarray(lines.corner_kind[i, c]) == np.asarray(true_kind[i, k])
                )
    return {
        "detected_within_range": total,
        "matched_fraction": float(matched / max(total, 1)),
        "angle_deg_median": float(np.median(angles)) if angles else None,
        "offset_m_median": float(np.median(offsets)) if offsets else None,
        "circle_chords": circle,
        "corners_near_truth": corner_total,
        "corner_type_accuracy": float(corner_right / max(corner_total, 1)),
    }


def pixel_accuracy(pred, truth, unknown: int = 8) -> dict:
    """Accuracy of predicted classes over pixels whose truth is a field colour."""
    pred, truth = np.asarray(pred), np.asarray(truth)
    known = truth != unknown
    per_class = {int(c): float((pred[truth == c] == c).mean()) for c in np.unique(truth[known])}
    return {
        "accuracy": float((pred[known] == truth[known]).mean()),
        "unknown_rate": float((pred[known] == unknown).mean()),
        "backdrop_unknown": float((pred[~known] == unknown).mean()) if (~known).any() else None,
        "per_class": per_class,
    }
