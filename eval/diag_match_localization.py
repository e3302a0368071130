"""Why robots get lost in a physics match: per robot and camera frame, what it saw and
what it believed, against the truth (C MuJoCo path).

    python eval/diag_match_localization.py --per-side 4 --frames 300 --against-off \
        --out out/diag/loc.json

Plays ``--matches`` matches of ``--strategy`` (``--against-off``: against switched-off
robots, ``tournament.switched_off_params``; else against itself) and records, every
frame for every robot in play: the lost flag, the position error of its estimate, the
estimate's spread, how many beacons, goal posts, lines and corners it reported, how many
of those do not match the field at its true pose (misreads: a landmark whose bearing is
more than ``MISREAD_BEARING`` off every candidate of its kind, or whose range is more
than ``MISREAD_RANGE`` off in ratio; a line or corner with no field line or corner of its
kind within those), which landmarks its camera had in view and which of those another
robot hid, whether the head was scanning, its role, whether it lay fallen, and the
distance to the nearest other robot. Prints the fractions per role and writes every
frame's numbers (compressed ``.npz`` beside ``--out``) and the summary (JSON).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np

from aibojax import field as fieldlib
from aibojax.config import ConfigError
from aibojax.io.common import atomic_write_text
from aibojax.localization import observation as obslib
from aibojax.localization.pwl import wrap_angle
from aibojax.match import physics as ph
from aibojax.match import tournament
from aibojax.robot import constants as C
from aibojax.sim import closed_loop as loop
from aibojax.strategy import tsd as tsdlib

MISREAD_BEARING = 0.3  # rad
MISREAD_RANGE = 0.5  # |measured / true - 1|
OCCLUDER_RADIUS = 0.1  # m, half the width of the renderer's robot box


def landmark_points(field=fieldlib.DEFAULT_FIELD) -> np.ndarray:
    """(8, 3) the four beacons' band centres and the four goal posts at half height,
    metres; rows 0-3 beacons (``BEACON_NAMES`` order), 4-5 yellow posts, 6-7 sky-blue."""
    beacons = np.asarray(fieldlib.beacon_positions(field))
    posts = np.asarray(fieldlib.goal_posts(field)).reshape(4, 2)
    z_b = field.beacon_height - 1.5 * field.beacon_band_height
    return np.concatenate([np.c_[beacons, np.full(4, z_b)],
                           np.c_[posts, np.full(4, field.goal_height / 2)]]).astype(np.float32)


def in_view(world: loop.LoopWorld, data, points: jax.Array) -> tuple[jax.Array, jax.Array]:
    """(R, P) bool each landmark point (P, 3) inside each robot's camera field of view,
    and (R, P) bool of those, hidden behind another robot (its torso within
    ``OCCLUDER_RADIUS`` of the line of sight, nearer than the point)."""
    poses = loop.data_poses(world, data)
    vis, hid = [], []
    for i, r in enumerate(world.robots):
        pos = data.cam_xpos[r.camera]
        rot = data.cam_xmat[r.camera].reshape(3, 3)
        p = (points - pos) @ rot  # camera frame: x right, y up, looking along -z
        ahead = -p[:, 2]
        ok = ((ahead > 0.05)
              & (jnp.abs(jnp.arctan2(p[:, 0], ahead)) < np.radians(C.CAMERA_FOVX_DEG) / 2)
              & (jnp.abs(jnp.arctan2(p[:, 1], ahead)) < np.radians(C.CAMERA_FOVY_DEG) / 2))
        eye = pos[:2]
        seg = points[:, :2] - eye  # (P, 2)
        length = jnp.linalg.norm(seg, axis=1)
        others = jnp.stack([poses[j, :2] for j in range(len(world.robots)) if j != i])
        rel = others - eye  # (O, 2)
        along = rel @ seg.T / length  # (O, P)
        across = jnp.abs(rel[:, None, 0] * seg[None, :, 1]
                         - rel[:, None, 1] * seg[None, :, 0]) / length
        behind = jnp.any((along > 0) & (along < length) & (across < OCCLUDER_RADIUS), axis=0)
        vis.append(ok)
        hid.append(ok & behind)
    return jnp.stack(vis), jnp.stack(hid)


def misreads(pose: jax.Array, obs, features: obslib.FieldFeatures) -> dict:
    """Counts () int32 of one robot's reported landmarks, lines and corners, and of
    those that fit nothing of their kind at the true ``pose`` (3,)."""
    d_hat, b_hat = obslib.range_bearing(pose, features.landmark_xy[obs.lm_kind])
    fits = ((jnp.abs(wrap_angle(obs.lm_bearing[:, None] - b_hat)) < MISREAD_BEARING)
            & (jnp.abs(obs.lm_dist[:, None] / jnp.maximum(d_hat, 1e-3) - 1) < MISREAD_RANGE)
            & features.landmark_mask[obs.lm_kind])
    lm_bad = obs.lm_valid & ~jnp.any(fits, axis=1)
    d_hat, b_hat = obslib.line_range_bearing(pose, features.line_a, features.line_b)
    fits = ((jnp.abs(wrap_angle(obs.line_bearing[:, None] - b_hat)) < MISREAD_BEARING)
            & (jnp.abs(obs.line_dist[:, None] - d_hat)
               < MISREAD_RANGE * jnp.maximum(d_hat, 0.2)))
    line_bad = obs.line_valid & ~jnp.any(fits, axis=1)
    d_hat, b_hat = obslib.range_bearing(pose, features.corner_xy)
    fits = ((jnp.abs(wrap_angle(obs.corner_bearing[:, None] - b_hat)) < MISREAD_BEARING)
            & (jnp.abs(obs.corner_dist[:, None] / jnp.maximum(d_hat, 1e-3) - 1) < MISREAD_RANGE)
            & (obs.corner_kind[:, None] == features.corner_kind[None]))
    corner_bad = obs.corner_valid & ~jnp.any(fits, axis=1)
    lm_kind = obs.lm_kind
    return dict(
        beacons=jnp.sum(obs.lm_valid & (lm_kind < 4)), posts=jnp.sum(obs.lm_valid & (lm_kind >= 4)),
        lines=jnp.sum(obs.line_valid), corners=jnp.sum(obs.corner_valid),
        beacons_bad=jnp.sum(lm_bad & (lm_kind < 4)), posts_bad=jnp.sum(lm_bad & (lm_kind >= 4)),
        lines_bad=jnp.sum(line_bad), corners_bad=jnp.sum(corner_bad))


def recorder(match: ph.PhysicsMatch):
    """Jitted (state (W, ...), truth before the frame) -> this frame's numbers
    {name: (W, R)} and the truth for the next frame."""
    world = match.world
    features = obslib.field_features()
    points = jnp.asarray(landmark_points())

    def truth(state):
        data = state.data
        poses = loop.data_poses(world, data)
        vis, hid = in_view(world, data, points)
        gap = jnp.linalg.norm(poses[:, None, :2] - poses[None, :, :2], axis=-1)
        gap = jnp.where(jnp.eye(len(world.robots), dtype=bool), jnp.inf, gap)
        return dict(pose=poses, in_view=jnp.sum(vis, 1), hidden=jnp.sum(hid, 1),
                    nearest=jnp.min(gap, 1), fallen=ph.torso_fallen(world, data))

    def one(state, ref, before):
        agents = state.agents
        est = jax.vmap(world.agent.pose_estimate)(agents)
        spread = jax.vmap(lambda a: world.agent.localizer.estimate(a.loc)[1])(agents) \
            if world.agent.localizer is not None else jnp.zeros_like(est)
        counts = jax.vmap(misreads, in_axes=(0, 0, None))(before["pose"], agents.seen,
                                                          features)
        row = dict(
            error=jnp.linalg.norm(est[:, :2] - before["pose"][:, :2], axis=1),
            heading_error=jnp.abs(wrap_angle(est[:, 2] - before["pose"][:, 2])),
            spread=jnp.max(spread[:, :2], axis=1), lost=agents.lost,
            ball_seen=agents.ball_seen, scanning=state.command.looking,
            role=state.command.role, kicking=state.command.kick >= 0, removed=ref.removed,
            **counts,
            **{k: before[k] for k in ("in_view", "hidden", "nearest", "fallen")})
        return row, truth(state)

    return jax.jit(jax.vmap(one)), jax.jit(jax.vmap(truth))


def summarize(rows: dict, on: np.ndarray) -> dict:
    """Means over frames and robots in play, per role and overall."""
    def stats(mask):
        n = int(mask.sum())
        if not n:
            return {"robot_frames": 0}
        out = {"robot_frames": n}
        for k in ("lost", "scanning", "ball_seen", "fallen"):
            out[f"{k}_fraction"] = float(rows[k][mask].mean())
        out["error_median_m"] = float(np.median(rows["error"][mask]))
        out["error_p95_m"] = float(np.percentile(rows["error"][mask], 95))
        out["spread_median_m"] = float(np.median(rows["spread"][mask]))
        for k in ("beacons", "posts", "lines", "corners", "beacons_bad", "posts_bad",
                  "lines_bad", "corners_bad", "in_view", "hidden"):
            out[f"{k}_per_frame"] = float(rows[k][mask].mean())
        out["no_landmark_fraction"] = float(((rows["beacons"] + rows["posts"])[mask] == 0).mean())
        out["robot_within_0.5m_fraction"] = float((rows["nearest"][mask] < 0.5).mean())
        return out

    summary = {"all": stats(on)}
    for k, name in enumerate(tsdlib.ROLE_NAMES):
        summary[name] = stats(on & (rows["role"] == k))
    return summary


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--out", required=True, help="summary JSON path")
    ap.add_argument("--per-side", type=int, default=4)
    ap.add_argument("--matches", type=int, default=1)
    ap.add_argument("--frames", type=int, default=300,
                    help="camera frames (32 ms) played, all in the first half")
    ap.add_argument("--half-seconds", type=float, default=None,
                    help="play two whole halves of this many s instead of --frames")
    ap.add_argument("--localization", default="plpdl")
    ap.add_argument("--strategy", default="fuzzy_tsd")
    ap.add_argument("--against-off", action="store_true",
                    help="the other team's robots switched off")
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args(argv)
    if args.frames < 2:
        ap.error(f"--frames {args.frames}: must be >= 2")
    if args.half_seconds is not None and args.half_seconds <= 0:
        ap.error(f"--half-seconds {args.half_seconds}: must be > 0")
    try:
        match = ph.PhysicsMatch(ph.PhysicsMatchConfig(
            per_side=args.per_side, localization=args.localization,
            half_seconds=args.half_seconds or args.frames * ph.frame_period()))
    except ConfigError as e:
        ap.error(str(e))
    if args.half_seconds is not None:
        args.frames = 2 * match.cfg.half_frames
    n = match.cfg.num_robots
    if args.against_off:
        params, playing = tournament.switched_off_params(match, args.strategy, args.matches, n)
    else:
        s = tournament.named_strategy(args.strategy)
        params = jax.tree.map(lambda *x: np.stack(x), *[match.params(s, s, seed=i)
                                                        for i in range(args.matches)])
        playing = None
    params = jax.tree.map(jnp.asarray, params)
    record, truth = recorder(match)
    keys = jax.random.split(jax.random.key(args.seed), args.matches)
    frames = []
    prev = {}

    def observe(state, ref):
        if "truth" not in prev:  # the first frame: the kick-off places
            prev["truth"] = truth(state)
        row, prev["truth"] = record(state, ref, prev["truth"])
        frames.append(jax.tree.map(np.asarray, row))

    t0 = time.perf_counter()
    books, _ = ph.run_mujoco(match, keys, params, frames=args.frames, observe=observe)
    wall = time.perf_counter() - t0
    rows = {k: np.stack([f[k] for f in frames], axis=1) for k in frames[0]}  # (W, T, R)
    off = np.asarray(params.robot_off)[:, None, :]
    on = ~off & (rows["removed"] == 0)
    summary = {"config": vars(args), "wall_s": wall, "score": np.asarray(books.score).tolist(),
               "playing_team": None if playing is None else playing.tolist(),
               "per_role": summarize(rows, on)}
    per_robot = {f"r{i}": summarize({k: v[:, :, i:i + 1] for k, v in rows.items()},
                                    on[:, :, i:i + 1])["all"] for i in range(n)}
    summary["per_robot"] = per_robot
    # kicks commanded: frames where a robot in play starts commanding a kick skill
    k = rows["kicking"] & on
    starts = k & ~np.concatenate([np.zeros_like(k[:, :1]), k[:, :-1]], axis=1)
    summary["kicks_per_match"] = starts.sum(axis=(1, 2)).tolist()
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    np.savez_compressed(out.with_suffix(".npz"), robot_off=np.asarray(params.robot_off),
                        **rows)
    atomic_write_text(out, json.dumps(summary, indent=1))
    keys_ = ("robot_frames", "lost_fraction", "error_median_m", "spread_median_m",
             "beacons_per_frame", "posts_per_frame", "beacons_bad_per_frame",
             "posts_bad_per_frame", "lines_bad_per_frame", "in_view_per_frame",
             "hidden_per_frame", "scanning_fraction", "fallen_fraction")
    print("role/robot " + " ".join(k[:14] for k in keys_))
    for name, s in list(summary["per_role"].items()) + list(per_robot.items()):
        print(f"{name:10s} " + " ".join(f"{s.get(k, float('nan')):14.3f}" for k in keys_))
    print(f"score {summary['score']}, kicks commanded {summary['kicks_per_match']}, "
          f"wall {wall:.0f} s")
    return 0


if __name__ == "__main__":
    os.environ.setdefault("JAX_PLATFORMS", "cpu")
    sys.exit(main())
