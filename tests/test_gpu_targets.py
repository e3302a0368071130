"""``eval/gpu_targets.sh`` runs only on a GPU machine, where a broken command costs
device time: its commands are checked here without running them (``PYTHON=echo`` prints
each job's command line), against the options each script defines."""

import os
import re
import subprocess
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
JOBS = ("striker", "loop", "match", "profile", "off", "robin")
# Options every job script takes through aibojax.cli.run_job.
SHARED = {"--out", "--config", "--no-progress"}


def _run(tmp_path, *args, python="echo"):
    env = dict(os.environ, PYTHON=python)
    return subprocess.run(["bash", "eval/gpu_targets.sh", str(tmp_path), *args], cwd=ROOT,
                          env=env, capture_output=True, text=True, timeout=60)


def test_every_job_calls_a_script_with_options_it_defines(tmp_path):
    done = _run(tmp_path)
    assert done.returncode == 0, done.stderr
    for job in JOBS:
        line = (tmp_path / f"{job}.log").read_text().split()
        script = ROOT / line[0]
        assert script.is_file(), f"{job}: no script {line[0]}"
        defined = set(re.findall(r'"(--[a-z][a-z-]*)"', script.read_text())) | SHARED
        used = {w for w in line[1:] if w.startswith("--")}
        assert used <= defined, f"{job}: {sorted(used - defined)} not options of {line[0]}"
    assert (tmp_path / "jobs.txt").read_text().count("rc=0") == len(JOBS)


def test_a_job_out_of_time_is_reported_and_the_next_still_runs(tmp_path):
    slow = tmp_path / "slow_python"
    slow.write_text('#!/bin/sh\nsleep 3\necho "$@"\n')
    slow.chmod(0o755)
    done = _run(tmp_path, "loop:1", "striker", python=str(slow))
    assert done.returncode == 0
    jobs = (tmp_path / "jobs.txt").read_text().splitlines()
    assert jobs[0].startswith("loop: rc=124 (out of time")
    assert jobs[1].startswith("striker: rc=")


def test_an_unknown_job_is_named_before_any_job_runs(tmp_path):
    done = _run(tmp_path, "loop", "strikr")
    assert done.returncode == 2
    assert "unknown job 'strikr'" in done.stderr
    assert not (tmp_path / "jobs.txt").exists()


def test_a_bad_limit_is_named(tmp_path):
    done = _run(tmp_path, "striker:abc")
    assert done.returncode == 2
    assert "job 'striker': limit 'abc' is not a whole number" in done.stderr
