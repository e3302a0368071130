"""Time and memory per robot of every localizer, batched with vmap.

Each method gets the same batch of robots at random poses (states warmed up by a few
updates from a known pose, so densities and particles look like a tracking run) and
the same odometry and percepts. Per method it reports compile time apart, then the
time of one batched motion update and one batched sensor update, per robot, and the
bytes of belief per robot, all as ratios to MCL with 1000 particles measured in the
same run, and counts in each update's optimized program
(``aibojax.benchmark.hlo_op_counts``: ops, fusions, the longest chain of dependent
ops, sorts, loops), which say how many kernels a GPU
launches one after another. The methods are timed in interleaved rounds (every method
once a round), so load from other jobs on a shared machine hits them alike; the figure
is the fastest round (``--stat median`` for the median). Runs unchanged on CPU and GPU
(``jax.default_backend()`` is recorded); ``--gpu`` picks the GPU sizes. The robots are
sharded over every device (``aibojax.distributed``; padded to a multiple of their count,
the padding not counted); on several devices each method's estimates after a few updates
are checked to equal those on one device (``sharding_check``, in the JSON).

    python eval/bench_localization.py --robots 32 --out out/bench/localization.json
    python eval/bench_localization.py --gpu --out out/bench/localization_gpu.json
"""

from __future__ import annotations

import argparse
import functools
import platform
import time
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np

from aibojax import distributed
from aibojax.benchmark import batch_sizes, hlo_op_counts
from aibojax.io.common import write_json_document
from aibojax.localization import LocalizationParams, SensorSim, make_localizer, simulate_percepts

DEFAULT_METHODS = ("plpdl:16", "plpdl:32", "plpdl:64", "markov:40", "markov:20",
                   "markov:10", "mcl:100", "mcl:1000", "mcl_srl:1000")
BASELINE = "mcl-1000"


GPU_ROBOTS = (1000, 4096)
GPU_REPEATS = 20


def _tree_bytes(tree) -> int:
    return int(sum(np.asarray(x).nbytes for x in jax.tree.leaves(tree)))


def prepare_method(spec: str, robots: int, seed: int):
    """Compile one method's batched updates and warm its states up. Returns (info,
    timer): ``timer(i)`` runs round i and returns (motion s, sensor s)."""
    method, size = spec.split(":")
    loc = make_localizer(method, int(size))
    params = LocalizationParams()
    key = jax.random.key(seed)
    k_pose, k_init, k_obs, k_run = jax.random.split(key, 4)
    lim = jnp.array([2.5, 1.6, np.pi])
    poses = jax.random.uniform(k_pose, (robots, 3), minval=-1.0, maxval=1.0) * lim
    pans = jnp.zeros((robots,))
    obs_keys = jax.random.split(k_obs, robots)
    percepts = jax.vmap(simulate_percepts, in_axes=(0, 0, 0, None, None))(
        obs_keys, poses, pans, loc.features, SensorSim())
    odo = jnp.tile(jnp.array(ODOMETRY), (robots, 1))
    # Sharded over the devices, padded to a multiple of their count.
    poses_sh, percepts, odo = distributed.shard((poses, percepts, odo))
    init = jax.jit(jax.vmap(lambda k, p: loc.init(k, params, p)))
    motion = jax.jit(jax.vmap(loc.motion_update))
    sensor = jax.jit(jax.vmap(loc.sensor_update))
    estimate = jax.jit(jax.vmap(loc.estimate))
    keys = distributed.shard(jax.random.split(k_init, robots))

    t0 = time.perf_counter()
    state = jax.block_until_ready(init(keys, poses_sh))
    # compiled once: the calls below find the same executables
    hlo_motion = hlo_op_counts(motion.lower(state, odo, keys).compile().as_text())
    state = jax.block_until_ready(motion(state, odo, keys))
    t_compile_motion = time.perf_counter() - t0
    t0 = time.perf_counter()
    hlo_sensor = hlo_op_counts(sensor.lower(state, percepts, keys).compile().as_text())
    state = jax.block_until_ready(sensor(state, percepts, keys))
    t_compile_sensor = time.perf_counter() - t0
    for _ in range(3):  # warm the beliefs up
        state = sensor(motion(state, odo, keys), percepts, keys)
    jax.block_until_ready(state)

    def timer(i):
        ks = distributed.shard(jax.random.split(jax.random.fold_in(k_run, i), robots))
        jax.block_until_ready(ks)
        t = time.perf_counter()
        jax.block_until_ready(motion(state, odo, ks))
        t_motion = time.perf_counter() - t
        t = time.perf_counter()
        jax.block_until_ready(sensor(state, percepts, ks))
        return t_motion, time.perf_counter() - t

    pose = distributed.gather(estimate(state)[0], robots)
    err = np.hypot(*(pose[:, :2] - np.asarray(poses[:, :2])).T)
    info = {
        "method": loc.name,
        "robots": robots,
        "compile_s": t_compile_motion + t_compile_sensor,
        "belief_bytes_per_robot": loc.memory_bytes,
        "state_bytes_per_robot": _tree_bytes(state) // distributed.padded_size(robots),
        "tracking_error_m_mean": float(np.mean(err)),
        "motion_hlo": hlo_motion,
        "sensor_hlo": hlo_sensor,
    }
    return info, timer


ODOMETRY = (0.02, 0.0, 0.03)  # m, m, rad: one motion update's odometry


@functools.cache
def _tracker(spec: str):
    """One robot from (key, pose (3,)): init at the pose, three motion and sensor
    updates on percepts simulated there; returns the estimated pose (3,)."""
    method, size = spec.split(":")
    loc = make_localizer(method, int(size))
    params = LocalizationParams()

    def one(element):
        key, pose = element
        k_obs, k_init, k_run = jax.random.split(key, 3)
        percepts = simulate_percepts(k_obs, pose, jnp.zeros(()), loc.features, SensorSim())
        state = loc.init(k_init, params, pose)
        for i in range(3):
            k = jax.random.fold_in(k_run, i)
            state = loc.sensor_update(loc.motion_update(state, jnp.array(ODOMETRY), k),
                                      percepts, k)
        return loc.estimate(state)[0]

    return one


def sharding_check(spec: str, robots: int, seed: int = 0) -> dict:
    """``robots`` tracked (``_tracker``) on all devices against the first one alone: the
    device count, whether the estimates are equal, and their largest difference."""
    keys = jax.random.split(jax.random.key(seed), robots)
    lim = np.array([2.5, 1.6, np.pi])
    poses = np.random.default_rng(seed).uniform(-1.0, 1.0, (robots, 3)) * lim
    batch = (keys, poses.astype(np.float32))
    with distributed.first_devices(1):
        one = distributed.batch_map(_tracker(spec), batch)
    every = distributed.batch_map(_tracker(spec), batch)
    diff = float(np.max(np.abs(one - every)))
    return {"method": spec, "devices": jax.device_count(), "robots": robots,
            "equal": diff == 0.0, "max_abs_diff": diff}


def bench_size(specs, robots: int, repeats: int, seed: int, stat: str) -> list[dict]:
    """Rows of every method at one batch size, timed in interleaved rounds."""
    prepared = []
    for spec in specs:
        prepared.append(prepare_method(spec, robots, seed))
        print(f"{prepared[-1][0]['method']:>14}: compiled in "
              f"{prepared[-1][0]['compile_s']:.1f} s", flush=True)
    times = [[] for _ in prepared]
    for i in range(repeats):
        for j, (_, timer) in enumerate(prepared):
            times[j].append(timer(i))
    reduce = np.min if stat == "min" else np.median
    rows = []
    for (info, _), t in zip(prepared, times, strict=True):
        t_motion, t_sensor = (float(reduce(a)) for a in np.asarray(t).T)
        rows.append(info | {
            "motion_us_per_robot": 1e6 * t_motion / robots,
            "sensor_us_per_robot": 1e6 * t_sensor / robots,
            "update_us_per_robot": 1e6 * float(reduce(np.sum(t, axis=1))) / robots,
        })
    base = next((r for r in rows if r["method"] == BASELINE), None)
    for r in rows:
        r["time_vs_mcl1000"] = (r["update_us_per_robot"] / base["update_us_per_robot"]
                                if base else None)
        r["memory_vs_mcl1000"] = (r["belief_bytes_per_robot"] / base["belief_bytes_per_robot"]
                                  if base else None)
    return rows


def _print_table(rows, robots: int, device: str, stat: str) -> None:
    print(f"\nlocalization benchmark, {robots} robots, {device}, {platform.node()}, "
          f"{stat} of interleaved rounds")
    print(f"{'method':>14} {'motion us':>10} {'sensor us':>10} {'update us':>10} "
          f"{'x MCL1000':>9} {'bytes':>8} {'x MCL1000':>9} {'compile s':>9}")
    for r in rows:
        tr = "" if r["time_vs_mcl1000"] is None else f"{r['time_vs_mcl1000']:.3f}"
        mr = "" if r["memory_vs_mcl1000"] is None else f"{r['memory_vs_mcl1000']:.3f}"
        print(f"{r['method']:>14} {r['motion_us_per_robot']:10.1f} "
              f"{r['sensor_us_per_robot']:10.1f} {r['update_us_per_robot']:10.1f} {tr:>9} "
              f"{r['belief_bytes_per_robot']:8d} {mr:>9} {r['compile_s']:9.1f}")
    print("\noptimized HLO of the batched updates (motion / sensor): ops (kernels), fusions, "
          "depth (longest chain of dependent kernels), sort, while, custom-call")
    print(f"{'method':>14} {'ops':>9} {'fusions':>9} {'depth':>9} {'sort':>7} {'while':>7} "
          f"{'custom':>7}")
    for r in rows:
        m, s = r["motion_hlo"], r["sensor_hlo"]
        cells = [f"{m[k]}/{s[k]}" for k in ("ops", "fusion", "depth", "sort", "while",
                                             "custom-call")]
        print(f"{r['method']:>14} " + " ".join(f"{c:>{w}}" for c, w in
                                                zip(cells, (9, 9, 9, 7, 7, 7), strict=True)))


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--robots", type=batch_sizes, default="100",
                    help="comma-separated batch sizes")
    ap.add_argument("--repeats", type=int, default=5, help="interleaved timing rounds")
    ap.add_argument("--gpu", action="store_true",
                    help=f"GPU sizes: robots {','.join(map(str, GPU_ROBOTS))}, "
                         f"{GPU_REPEATS} rounds (overrides --robots and --repeats)")
    ap.add_argument("--stat", choices=("min", "median"), default="min",
                    help="figure taken over the rounds")
    ap.add_argument("--methods", default=",".join(DEFAULT_METHODS),
                    help="comma-separated method:size list")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", default="out/bench/localization.json")
    args = ap.parse_args(argv)
    sizes = GPU_ROBOTS if args.gpu else tuple(args.robots)
    repeats = GPU_REPEATS if args.gpu else args.repeats
    if repeats <= 0:
        ap.error(f"--repeats {repeats}: must be positive")
    specs = [s for s in args.methods.split(",") if s]
    device = f"{jax.default_backend()}: {jax.devices()[0].device_kind}"
    checks = [sharding_check(spec, jax.device_count() + 1, args.seed)
              for spec in specs] if jax.device_count() > 1 else []
    for c in checks:
        print(f"{c['method']}: estimates on {c['devices']} devices vs one: equal {c['equal']}, "
              f"largest difference {c['max_abs_diff']:.3g}")
    rows = []
    for robots in sizes:
        size_rows = bench_size(specs, robots, repeats, args.seed, args.stat)
        _print_table(size_rows, robots, device, args.stat)
        rows += size_rows
    doc = {"format": "aibojax.localization.bench", "schema_version": 2,
           "backend": jax.default_backend(), "device": device, "host": platform.node(),
           "date": time.strftime("%Y-%m-%d %H:%M:%S UTC", time.gmtime()),
           "devices": jax.device_count(), "sharding_check": checks,
           "robots": list(sizes), "repeats": repeats, "stat": args.stat, "rows": rows}
    write_json_document(Path(args.out), doc)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
