"""Re-learn the kicks, get-ups and the grab's hold gait for the calibrated ERS-7 servos
(C MuJoCo, CPU) and write their tables to ``assets/skills``: every shipped learned table is
reproduced by

    python train/learn_skills.py --skills kick_forward kick_left getup_back getup_side
    python train/learn_skills.py --skills grab
    python train/learn_skills.py --skills grab_walk

Each search (``aibojax.learn.keyframes.search``) starts from the get-up table in
``assets/skills`` or the hand-designed lunge kick (``aibojax.learn.kick.lunge_base``), and
samples ``--samples`` tables around it, then runs ``--iterations`` policy-gradient rounds
of ``--policies`` perturbations, each candidate scored in ``--worlds`` randomized worlds
(``aibojax.learn.kick``, ``aibojax.learn.getup``, ``aibojax.learn.hold``: the grab's hold
gait, the ellipse of the turn holding the ball; ``grab_walk``: its hold walk, the ellipse
of the walk ahead holding the ball, searched after the turn). ``kick_right`` is written as
the learned left kick mirrored. The search log goes to ``--log`` (JSON).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import time

import numpy as np

from aibojax.io.common import atomic_write_text
from aibojax.io.skill_table import load_skill_tables, write_skill_table
from aibojax.learn import getup, hold, keyframes, kick
from aibojax.motion import skills as sk
from aibojax.motion.controller import MotionController
from aibojax.sim.skill_eval import skill_scene

KICKS = {"kick_forward": ("kick_forward_learned", sk.KICK_FORWARD),
         "kick_left": ("kick_left", sk.KICK_LEFT)}
KICK_DESCRIPTIONS = {
    "kick_forward": "Forward lunge kick: the hind legs crouch, then extend and swing back, "
                    "throwing the body forward while the left front leg swings forward into "
                    "the ball (0.13 m ahead, 0.10 m left).",
    "kick_left": "Left lunge kick: the body lunges as in the forward kick while the left "
                 "front leg swings out to the left; the ball at its outer side (0.12 m ahead, "
                 "0.13 m left) leaves to the front left.",
}
GETUPS = {"getup_back": "back", "getup_side": "side"}
GRAB_DESCRIPTION = (
    "The grab (report 6.1.2): front legs open, neck lowered fully (-80 degrees), the head "
    "nodded up so the chin comes down over the ball; the last keyframe is the head pose held "
    "while walking and turning with the ball (neck and nod chosen by search in C MuJoCo for "
    "a ball kept under the chin over a half turn). hold_gait: the ellipse and rotation "
    "centre of the turn holding the ball, searched from the default ellipse about 0.25 m "
    "ahead by python train/learn_skills.py --skills grab.")
HOLD_WALK_DESCRIPTION = (
    "hold_gait.walk_params: the ellipse of the walk straight ahead holding the ball, "
    "searched from the walk's default ellipse by python train/learn_skills.py --skills "
    "grab_walk")


def family_and_evaluator(skill: str, tables: dict, scene, worlds: int, from_table: bool):
    """(family, evaluate, output table name) of one searchable skill; a kick starts from
    its table in ``tables`` where ``from_table``, else from the lunge design; the grab's
    hold gait from its table's where ``from_table``, else from the default ellipse."""
    if skill in KICKS:
        name, k = KICKS[skill]
        base = tables[name] if from_table else dataclasses.replace(
            kick.lunge_base(k), name=name, description=KICK_DESCRIPTIONS[skill])
        return kick.kick_family(base), kick.kick_evaluator(scene, k, worlds), name
    if skill == "grab":
        base = tables["grab"] if from_table else dataclasses.replace(
            tables["grab"], hold_gait=None, description=GRAB_DESCRIPTION)
        controller = MotionController(sk.SkillBank.from_tables(tables))
        return hold.hold_family(base), hold.hold_evaluator(scene, controller, worlds), "grab"
    if skill == "grab_walk":
        base = tables["grab"]
        if not from_table and base.hold_gait is not None:
            gait = {k: v for k, v in base.hold_gait.items() if k != "walk_params"}
            base = dataclasses.replace(base, hold_gait=gait)
        base = dataclasses.replace(base, description=base.description.split(
            HOLD_WALK_DESCRIPTION)[0].rstrip() + " " + HOLD_WALK_DESCRIPTION)
        controller = MotionController(sk.SkillBank.from_tables(tables))
        return (hold.hold_walk_family(base),
                hold.hold_evaluator(scene, controller, worlds, walking=True), "grab")
    if skill in GETUPS:
        return (getup.getup_family(tables[skill]),
                getup.getup_evaluator(scene, GETUPS[skill], worlds), skill)
    raise ValueError(f"skill {skill!r} unknown; use one of "
                     f"{sorted({**KICKS, **GETUPS, 'grab': 0, 'grab_walk': 0})}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--skills", nargs="+", default=[*KICKS, *GETUPS, "grab", "grab_walk"])
    parser.add_argument("--samples", type=int, default=72)
    parser.add_argument("--iterations", type=int, default=20)
    parser.add_argument("--policies", type=int, default=8)
    parser.add_argument("--worlds", type=int, default=8)
    parser.add_argument("--spread", type=float, default=2.0)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--from-table", action="store_true",
                        help="kicks and the hold gait start from their tables in --out "
                             "(a second run)")
    parser.add_argument("--out", default=str(sk.SKILLS_DIR))
    parser.add_argument("--log", default="skill_search_log.json")
    args = parser.parse_args()
    tables = load_skill_tables(args.out)
    scene = skill_scene("ers7")
    logs = {}
    for skill in args.skills:
        family, evaluate, name = family_and_evaluator(skill, tables, scene, args.worlds,
                                                          args.from_table)
        t0 = time.perf_counter()
        best, log = keyframes.search(family, evaluate, args.samples, args.iterations,
                                     args.policies, args.seed, args.spread,
                                     progress=lambda m, s=skill: print(f"{s}: {m}", flush=True))
        minutes = (time.perf_counter() - t0) / 60
        run = (f"{args.samples} samples within {args.spread} perturbations, then "
               f"{args.iterations} policy-gradient rounds x {args.policies + 1} tables x "
               f"{args.worlds} worlds, seed {args.seed}, C MuJoCo, {minutes:.1f} min on CPU")
        base = family.base.description
        desc = (f"{base} ({run})." if skill == "grab_walk" else
                f"{base} Then re-learned ({run})." if "Re-learned" in base else
                f"{base} Re-learned for the calibrated ers7 servos by train/learn_skills.py "
                f"({run}).")
        table = family.table(best, desc)
        write_skill_table(f"{args.out}/{name}.json", table)
        tables[name] = table  # the hold walk searched after the turn starts from it
        if skill == "kick_left":
            right = keyframes.mirrored(table, "kick_right")
            write_skill_table(f"{args.out}/kick_right.json", dataclasses.replace(
                right, description="The left kick mirrored. " + desc))
        logs[skill] = {"theta": np.asarray(best).tolist(), "minutes": minutes, "log": log}
        atomic_write_text(args.log, json.dumps(logs, indent=1))
        print(f"{skill}: wrote {name} in {minutes:.1f} min", flush=True)


if __name__ == "__main__":
    main()
