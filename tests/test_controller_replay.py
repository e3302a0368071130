"""Recordings in the controller: telemetry read back from a physics match replay, an
abstract match trace and a scenario trace equals what was written, and the replay clock
plays, steps and seeks within the file."""

import json

import jax
import numpy as np
import pytest

from aibojax.controller.recording import ReplayClock, load_recording
from aibojax.io.common import TableError, read_npz, write_npz_with_header
from aibojax.match import replay

T, R = 30, 2


def make_replay(path, t=T, r=R):
    """A small replay written by the match's own writer: the ball rolls along +x at
    0.5 m/s, robot i stands at x = i - 0.5 turning, team i % 2."""
    rng = np.random.default_rng(0)
    time = np.arange(t) * replay.REPLAY_EVERY * 0.032
    pose = np.zeros((t, r, 3))
    pose[..., 0] = np.arange(r) - 0.5
    pose[..., 2] = 0.1 * time[:, None]
    records = {
        "time": time, "half": (time > time[t // 2]).astype(np.int32),
        "score": np.zeros((t, 2), np.int32), "pose": pose,
        "joints": rng.normal(size=(t, r, 17)),
        "ball": np.stack([-1 + 0.5 * time, np.full(t, 0.3), np.full(t, 0.04)], -1),
        "estimate": pose + 0.01, "pose_reliability": np.full((t, r), 0.8),
        "ball_reliability": np.full((t, r), 0.5), "role": np.ones((t, r), np.int32),
        "command": np.tile([0.2, 0.7, -0.1], (t, r, 1)),
        "kick": np.zeros((t, r), np.int32), "leds": np.ones((t, r, 3), bool),
        "removed": np.zeros((t, r), np.int32),
    }
    replay.save(path, records, [i % 2 for i in range(r)], meta={"test": True})
    return records


def test_telemetry_follows_the_records(tmp_path):
    path = tmp_path / "match.npz"
    records = make_replay(path)
    rec = load_recording(path)
    assert rec.num_robots == R and len(rec.times) == T
    for k in (0, 7, T - 1):
        st = rec.session_status(k, playing=False, speed=1.0)
        assert st["robots"] == R and st["half"] == records["half"][k]
        for i in range(R):
            tel = rec.robot_telemetry(k, i)
            np.testing.assert_allclose(tel["pose"], records["pose"][k, i])
            np.testing.assert_allclose(tel["belief"], records["estimate"][k, i])
            np.testing.assert_allclose(tel["ball"], records["ball"][k])
            assert tel["team"] == ("red", "blue")[i % 2] and tel["role"] == "defender"
            assert tel["command"]["speed"] == pytest.approx(0.7)
        # The ball rolls at 0.5 m/s along +x: its velocity from neighbouring records.
        np.testing.assert_allclose(rec.robot_telemetry(k, 0)["ball_velocity"], (0.5, 0.0),
                                   atol=1e-9)
    # A time between two records shows the earlier one.
    assert rec.index(rec.times[5] + 0.01) == 5 and rec.index(-1.0) == 0


def test_clock_plays_steps_and_seeks(tmp_path):
    path = tmp_path / "match.npz"
    make_replay(path)
    clock = ReplayClock(load_recording(path))
    times = clock.recording.times
    clock.advance(1.0)
    assert clock.time == times[0]  # paused: nothing moves
    clock.playing, clock.speed = True, 2.0
    clock.advance(0.5)
    assert clock.time == pytest.approx(times[0] + 1.0)
    clock.step()
    assert not clock.playing and clock.time == times[clock.recording.index(1.0) + 1]
    clock.seek(1e3)
    assert clock.time == times[-1]
    clock.playing = True
    clock.advance(1.0)
    assert not clock.playing  # stops at the end


def test_bad_file_names_the_problem(tmp_path):
    bad = tmp_path / "scene.npz"
    np.savez(bad, time=np.zeros(3))
    with pytest.raises(TableError, match="header"):
        load_recording(bad)


def test_abstract_match_trace_round_trip(tmp_path):
    from aibojax.controller.recording import save_abstract_trace
    from aibojax.match.abstract import Snapshot

    t, r = 12, 8
    rng = np.random.default_rng(1)
    snap = Snapshot(ball_xy=rng.uniform(-2, 2, (t, 2)), poses=rng.uniform(-2, 2, (t, r, 3)),
                    score=np.cumsum(rng.integers(0, 2, (t, 2)), 0),
                    leds=rng.integers(0, 2, (t, r, 3)).astype(bool))
    path = tmp_path / "abstract.npz"
    save_abstract_trace(path, snap, 0.5, [0] * 4 + [1] * 4, meta={"seed": 3})
    rec = load_recording(path)
    assert rec.num_robots == r and rec.header["meta"] == {"seed": 3}
    np.testing.assert_allclose(rec.times, 0.5 * np.arange(1, t + 1))
    k = 5
    st = rec.session_status(k, playing=False, speed=1.0)
    assert st["score"] == list(snap.score[k]) and st["recording"] == "aibojax.abstract_trace"
    tel = rec.robot_telemetry(k, 6)
    np.testing.assert_allclose(tel["pose"], snap.poses[k, 6], rtol=1e-6)
    np.testing.assert_allclose(tel["ball"][:2], snap.ball_xy[k], rtol=1e-6)
    assert tel["leds"] == list(snap.leds[k, 6]) and tel["team"] == "blue"
    # What the abstract match does not keep is None, not made up.
    assert tel["belief"] == [None] * 3 and tel["command"] is None and tel["role"] is None
    # Wrong shapes are refused, naming the field.
    with pytest.raises(ValueError, match="poses"):
        save_abstract_trace(path, snap.replace(poses=snap.poses[:, :7]), 0.5, [0] * 8)


def test_scenario_trace_plays_a_chosen_world(tmp_path):
    from aibojax.localization.observation import empty_percepts
    from aibojax.sim import scenarios as sc

    w, t = 2, 6
    rng = np.random.default_rng(2)
    goal = np.zeros((w, t), np.int32)
    goal[1, 3] = 1
    trace = sc.Trace(pose=rng.normal(size=(w, t, 3)), estimate=rng.normal(size=(w, t, 3)),
                     ball=rng.normal(size=(w, t, 3)), lost=rng.random((w, t)) > 0.5,
                     sensing=rng.random((w, t)) > 0.5, ball_seen=rng.random((w, t)) > 0.5,
                     ball_visible=rng.random((w, t)), holding=np.zeros((w, t), bool),
                     goal=goal, out=np.zeros((w, t), bool), kick=np.zeros((w, t), np.int32),
                     ball_belief=np.zeros((w, t, 2)), odometry=np.zeros((w, t, 3)),
                     seen=jax.tree.map(lambda x: np.broadcast_to(np.asarray(x), (w, t) + x.shape),
                                       empty_percepts()))
    path = tmp_path / "striker_trace.npz"
    sc.save_trace(path, trace)
    rec = load_recording(f"{path}#1")
    assert rec.num_robots == 1 and len(rec.times) == t
    for k in range(t):
        tel = rec.robot_telemetry(k, 0)
        np.testing.assert_allclose(tel["pose"], trace.pose[1, k])
        np.testing.assert_allclose(tel["belief"], trace.estimate[1, k])
        assert tel["lost"] == trace.lost[1, k] and tel["ball_seen"] == trace.ball_seen[1, k]
        assert rec.session_status(k, False, 1.0)["score"] == [int(k >= 3), 0]
    np.testing.assert_allclose(load_recording(path).robot_telemetry(0, 0)["pose"],
                               trace.pose[0, 0])
    with pytest.raises(TableError, match="world 2"):
        load_recording(f"{path}#2")


def test_walk_episode_plays_the_walk_c_mujoco_walked(tmp_path):
    """A walk episode (the forward gait, 1 s, C MuJoCo) read back gives the torso poses of
    MuJoCo's own state at each record, 25 a second, and no ball."""
    import mujoco

    from aibojax.learn import walk_outputs
    from aibojax.motion.walk import DEFAULT_VECTOR
    from aibojax.sim.walk_world import WalkWorld

    world = WalkWorld.create("fast")
    path = walk_outputs.write_episode(world, np.asarray(DEFAULT_VECTOR), 0.0, False, 1.0,
                                      tmp_path / "walk_episode.npz")
    rec = load_recording(path)
    assert rec.num_robots == 1 and rec.header["format"] == walk_outputs.EPISODE_FORMAT
    np.testing.assert_allclose(np.diff(rec.times), 1 / walk_outputs.EPISODE_HZ, atol=1e-9)
    assert len(rec.times) == walk_outputs.EPISODE_HZ
    # The last record is the state after the last frame: replay the same controls.
    model, data, frames = walk_outputs._walk(world, np.asarray(DEFAULT_VECTOR), 0.0, False, 1.0)
    for _ in frames:
        pass
    w, x, y, z = data.qpos[3:7]
    yaw = np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    tel = rec.robot_telemetry(len(rec.times) - 1, 0)
    np.testing.assert_allclose(tel["pose"], [data.qpos[0], data.qpos[1], yaw], atol=1e-5)
    assert tel["pose"][0] > 0.05  # it walked forward (0.1 m in its first second)
    assert tel["ball"] is None and tel["ball_velocity"] is None
    assert mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT,
                             rec.header["joint_names"][0]) >= 0

    with np.load(path) as z:
        arrays = {k: z[k] for k in z.files}
    header = json.loads(arrays["header"].tobytes())
    bad = {**arrays, "header": np.frombuffer(json.dumps({**header, "schema_version": 9})
                                             .encode(), np.uint8)}
    np.savez(tmp_path / "bad.npz", **bad)
    with pytest.raises(TableError, match="schema_version"):
        load_recording(tmp_path / "bad.npz")
    np.savez(tmp_path / "short.npz", **{**arrays, "pose": arrays["pose"][:, :2]})
    with pytest.raises(TableError, match="'pose'"):
        load_recording(tmp_path / "short.npz")


def test_scenario_trace_versions(tmp_path):
    """A schema-1 trace (no header, without the fields schema 2 added; built here from
    the recorded loop inputs in tests/data) loads with those fields None; a header of
    another version is refused, naming it."""
    from pathlib import Path

    from aibojax.sim import scenarios as sc

    arrays = read_npz(Path(__file__).parent / "data" / "loop_kidnap_plpdl.npz")
    arrays.pop("header", None)
    schema_1 = tmp_path / "v1.npz"
    np.savez(schema_1, **{k: v for k, v in arrays.items()
                          if k.split(".")[1] not in sc.SCHEMA_2_FIELDS})
    old = sc.load_trace(schema_1)
    assert old.kick is None and old.out is None and old.ball_belief is None
    assert old.pose.shape[-1] == 3 and old.odometry.shape == old.pose.shape
    newer = tmp_path / "v7.npz"
    write_npz_with_header(newer, arrays, {"format": sc.TRACE_FORMAT, "schema_version": 7})
    with pytest.raises(TableError, match="schema_version"):
        sc.load_trace(newer)
    no_pose = tmp_path / "nopose.npz"
    write_npz_with_header(no_pose, {k: v for k, v in arrays.items() if k != ".pose"},
                          {"format": sc.TRACE_FORMAT, "schema_version": sc.TRACE_SCHEMA_VERSION})
    with pytest.raises(TableError, match="'pose'"):
        sc.load_trace(no_pose)
