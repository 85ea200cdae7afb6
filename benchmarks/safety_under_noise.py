"""The shipped team_ppo on the hard tier with and without its safety layer (keep 0.24 m from a
teammate), kinematic twin, each task's test seeds: how much of the tier's headroom is the layer
reacting to the pose noise rather than the network.

    python benchmarks/safety_under_noise.py > results/suite/safety_under_noise.txt
"""

from __future__ import annotations

from siege_mj.evaluation.policies import SHIPPED_AGENT_POLICIES, AgentPolicy
from siege_mj.evaluation.runner import evaluate
from siege_mj.evaluation.shared import load_agent_actor
from siege_mj.task import suite


def main() -> None:
    print("team_ppo on the hard tier (kinematic, test seeds): success with / without its layer")
    for name in suite.names("hard"):
        named = suite.get(name)
        actor, _ = load_agent_actor(SHIPPED_AGENT_POLICIES["team_ppo"])
        with_layer = evaluate(AgentPolicy(actor, named.task.vehicle), named.task, "kinematic",
                              named.test_seeds, progress=False).summary["success_rate"]  # fmt: skip
        actor.safety = None
        without = evaluate(AgentPolicy(actor, named.task.vehicle), named.task, "kinematic",
                           named.test_seeds, progress=False).summary["success_rate"]  # fmt: skip
        print(f"  {name:<18} with the layer {with_layer:5.0%}   without {without:5.0%}")


if __name__ == "__main__":
    main()
