"""A shared actor with and without the per-agent safety layer, on a validation set of starts.

Plays ``--actor`` (a ``NAME.agent.pt`` or a shipped name) without a layer and with each
``keep_distance_m:horizon_s`` pair of ``--layers`` (siege_mj/policies/safety.py) on the same
``--episodes`` random starts per team size of the validation set (benchmarks/validation_set.py),
and prints success / collisions / escapes per n. ``--save STEM`` writes the actor with the one
layer of ``--layers`` as ``STEM.agent.pt``: the same weights, the layer in its options, what it was
trained on kept.

    python benchmarks/safety_layer.py [--actor baselines/init/team_ppo_stage3.agent.pt]
        [--layers 0.24:0.1,0.24:0.2] [--ns 3,4,5,6] [--episodes 200] [--backend kinematic]
        [--first-seed 2000000] [--save STEM]
"""

from __future__ import annotations

import argparse
import shlex
import sys
import time

import validation_set

from siege_mj.config import TaskConfig
from siege_mj.evaluation.policies import (
    SHIPPED_AGENT_POLICIES,
    AgentPolicy,
    PolicyError,
    resolve_agent_actor,
)
from siege_mj.evaluation.shared import load_agent_actor, save_agent_actor
from siege_mj.policies.safety import SafetyLayer


def parse_layers(text: str, max_speed_mps: float) -> list[SafetyLayer]:
    """``keep:horizon,...`` as layers; exits naming a malformed entry."""
    layers = []
    for entry in text.split(","):
        try:
            keep, horizon = (float(v) for v in entry.split(":"))
            layers.append(SafetyLayer(keep, horizon, max_speed_mps))
        except ValueError as err:
            sys.exit(f"safety_layer: --layers entry {entry!r}: want KEEP_M:HORIZON_S ({err})")
    return layers


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--actor", default="baselines/init/team_ppo_stage3.agent.pt")
    parser.add_argument("--layers", default="0.24:0.1", help="keep_distance_m:horizon_s,...")
    validation_set.add_arguments(parser)
    parser.add_argument("--save", metavar="STEM", help="write the actor with the one layer")
    args = parser.parse_args()
    task = TaskConfig()
    layers = parse_layers(args.layers, task.vehicle.max_speed_mps)
    if args.save and len(layers) != 1:
        parser.error("--save takes exactly one --layers entry")
    try:
        actor = resolve_agent_actor(args.actor)
    except PolicyError as err:
        sys.exit(f"safety_layer: --actor: {err}")
    started = time.perf_counter()
    print(f"{args.actor}: ", end="")
    validation_set.print_header(args, "layer (keep m, horizon s)", "success / collisions / escapes")
    for layer in [None, *layers]:
        actor.safety = layer
        cells = [
            f"{s['success_rate']:.1%} / {s['collision_rate']:.1%} / {s['escape_rate']:.1%}"
            for s in validation_set.summaries(lambda task: AgentPolicy(actor, task.vehicle), args)
        ]
        name = "none" if layer is None else f"{layer.keep_distance_m:g}, {layer.horizon_s:g}"
        print(f"| {name} | " + " | ".join(cells) + " |", flush=True)
    print(f"\n({time.perf_counter() - started:.0f} s)")
    if args.save:
        actor.safety = layers[0]
        _, metadata = load_agent_actor(SHIPPED_AGENT_POLICIES.get(args.actor, args.actor))
        command = "python benchmarks/safety_layer.py " + shlex.join(sys.argv[1:])
        path = save_agent_actor(args.save, actor, metadata["trained_on"], command)
        print(f"wrote {path}")


if __name__ == "__main__":
    main()
