"""The suite: named tasks, each a frozen task configuration with its seeds, team size and tier.

Registered the way dm_control's ``suite`` and MuJoCo Playground's registry register theirs: a task
is a name for one :class:`~siege_mj.config.TaskConfig` plus the episodes it is scored on. The gym
ids (``siege_mj/<Name>-v1``, with ``make_vec``), PettingZoo and dm_env (``task="<Name>"``) and the
CLI's ``--task NAME`` all read :data:`TASKS`, so a task is defined once.

Tiers:

- ``classic``: the task as the paper sets it and as this project has measured it (the paper's
  start, random starts at n = 3..6, the two held-out start sets);
- ``physics``: the same capture where contact physics matters (slippery floor, actuation latency,
  a heavy payload); MuJoCo only, since the kinematic twin has no friction or mass (it takes a
  latency, but a tier about contact physics is scored where contact is simulated);
- ``hard``: tasks with headroom, each with a feasibility ``witness``: a registered policy that is
  not learned and captures in at least 90 % of the test episodes
  (``benchmarks/hard_tier.py``, results/suite/). Today's hard tasks limit sensing: the pursuers
  see every pose with Gaussian noise (the capture, collisions and reward use the true poses); the
  witness, ``planner``, is ``traditional_team`` reading the true poses.

Seeds: an episode's seed fixes its start (``siege_mj.task.scenarios``). ``test_seeds`` are the
ones reports and regression tests use (0..99); ``heldout_seeds`` are never used by the project's
training, model selection (``eval_seed`` 1,000,000 on) or tests, for a final check of a tuned
method. A task whose starts come from a file (the held-out sets) plays its file's start i at
seed i and has no held-out seeds of its own; nor has the paper's single start.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

from siege_mj.config import BACKENDS, ConfigError, PhysicsParams, RandomizationConfig, TaskConfig
from siege_mj.task.scenarios import is_distribution

TIERS = ("classic", "physics", "hard")
TEST_SEEDS = range(0, 100)
HELDOUT_SEEDS = range(5_000_000, 5_000_100)
# The held-out start sets live in the repository's results/ (examples/make_heldout_scenarios.py drew
# them); they are not in the wheel.
REPOSITORY = Path(__file__).resolve().parents[2]


@dataclasses.dataclass(frozen=True)
class NamedTask:
    """One task of the suite: what is simulated (``task``) and which episodes score it."""

    name: str
    tier: str
    description: str
    task: TaskConfig
    backends: tuple[str, ...] = BACKENDS
    test_seeds: range = TEST_SEEDS
    heldout_seeds: range = HELDOUT_SEEDS
    witness: str | None = None  # a hard task's feasibility witness (a registered policy name)

    def __post_init__(self) -> None:
        if self.tier not in TIERS:
            raise ValueError(f"task {self.name}: tier must be one of {TIERS}, got {self.tier!r}")
        if (self.tier == "hard") != (self.witness is not None):
            raise ValueError(f"task {self.name}: a hard task, and only a hard one, has a witness")
        unknown = sorted(set(self.backends) - set(BACKENDS))
        if unknown or not self.backends:
            raise ValueError(f"task {self.name}: backends must be some of {BACKENDS}")

    @property
    def gym_id(self) -> str:
        return f"siege_mj/{self.name}-v1"

    @property
    def n_pursuers(self) -> int:
        return self.task.n_pursuers

    def check_backend(self, backend: str) -> None:
        """Raise :class:`ConfigError` unless the task runs on ``backend``."""
        if backend not in self.backends:
            raise ConfigError(
                f"task {self.name} runs on the {' or '.join(self.backends)} backend only, "
                f"not {backend!r}: {self.description}"
            )

    def summary(self) -> dict:
        """The row ``siege-mj tasks --json`` prints."""
        return {
            "name": self.name,
            "tier": self.tier,
            "n_pursuers": self.n_pursuers,
            "gym_id": self.gym_id,
            "backends": list(self.backends),
            "test_seeds": [self.test_seeds.start, self.test_seeds.stop],
            "heldout_seeds": [self.heldout_seeds.start, self.heldout_seeds.stop],
            "witness": self.witness,
            "description": self.description,
        }


def _physics(**changes: float) -> TaskConfig:
    return TaskConfig(physics=dataclasses.replace(PhysicsParams(), **changes))


def _heldout(file: str) -> TaskConfig:
    return TaskConfig(scenarios=str(REPOSITORY / "results" / file))


def _sensing(n_pursuers: int, position_noise_m: float, yaw_noise_rad: float) -> TaskConfig:
    """Random starts whose poses the pursuers see with noise; the physics as the defaults'.

    The noise comes through :class:`~siege_mj.config.RandomizationConfig`, whose physical ranges
    (latency included) are pinned to the default values: no physics is drawn.
    """
    p = PhysicsParams()
    pinned = {  # every drawn range, the latency's included, at the default value
        f.name: (float(getattr(p, f.name)),) * 2
        for f in dataclasses.fields(RandomizationConfig)
        if isinstance(f.default, tuple)
    }
    randomization = RandomizationConfig(
        enabled=True, position_noise_m=position_noise_m, yaw_noise_rad=yaw_noise_rad, **pinned
    )
    return TaskConfig(scenarios="random", n_pursuers=n_pursuers, randomization=randomization)


def _noisy(name: str, n: int, position_noise_m: float, yaw_noise_rad: float) -> NamedTask:
    return NamedTask(
        name,
        "hard",
        f"random starts, {n} pursuers seeing every pose with {position_noise_m * 1000:g} mm and "
        f"{yaw_noise_rad:g} rad of Gaussian noise",
        _sensing(n, position_noise_m, yaw_noise_rad),
        witness="planner",
    )


_PHYSICS_ONLY = ("mujoco", "mujoco_warp")

TASKS: dict[str, NamedTask] = {
    task.name: task
    for task in (
        NamedTask(
            "Paper",
            "classic",
            "the paper's Fig. 8 start at every episode, three pursuers",
            TaskConfig(scenarios="paper"),
            test_seeds=range(1),  # one start, one deterministic episode
            heldout_seeds=range(0),
        ),
        *(
            NamedTask(
                f"Random{n}",
                "classic",
                f"seeded random starts around the paper's layout, {n} pursuers",
                TaskConfig(scenarios="random", n_pursuers=n),
            )
            for n in (3, 4, 5, 6)
        ),
        NamedTask(
            "HeldOut",
            "classic",
            "held-out starts: the pursuers 0.6-1.2 m from the target at any bearing",
            _heldout("heldout_scenarios.json"),
            heldout_seeds=range(0),  # seed i plays the file's start i: the file is held out
        ),
        NamedTask(
            "HeldOutFar",
            "classic",
            "held-out starts: the pursuers 1.0-1.5 m all around the target",
            _heldout("heldout_far_scenarios.json"),
            heldout_seeds=range(0),
        ),
        NamedTask(
            "LowFriction",
            "physics",
            "random starts on a slippery floor: wheel-ground friction 0.3 instead of 1.0",
            _physics(wheel_friction=0.3),
            _PHYSICS_ONLY,
        ),
        NamedTask(
            "Latency",
            "physics",
            "random starts with 0.1 s (one control step) between a command and the wheels",
            _physics(actuation_latency_s=0.1),
            _PHYSICS_ONLY,
        ),
        NamedTask(
            "HeavyPayload",
            "physics",
            "random starts with every vehicle carrying a payload: 1.0 kg instead of 0.5 kg",
            _physics(vehicle_mass_kg=1.0),
            _PHYSICS_ONLY,
        ),
        _noisy("NoisySensing", 3, 0.06, 0.1),
        _noisy("NoisySensing4", 4, 0.05, 0.08),
        _noisy("NoisySensing6", 6, 0.04, 0.065),
        _noisy("VeryNoisySensing", 3, 0.1, 0.2),
    )
}


def get(name: str) -> NamedTask:
    """The named task ``name``; a ConfigError listing the names for an unknown one."""
    try:
        return TASKS[name]
    except (KeyError, TypeError):
        raise ConfigError(f"unknown task {name!r} (known: {', '.join(TASKS)})") from None


def names(tier: str | None = None) -> list[str]:
    """The tasks' names, of one tier or all, in registration order."""
    if tier is not None and tier not in TIERS:
        raise ConfigError(f"unknown tier {tier!r} (known: {', '.join(TIERS)})")
    return [name for name, task in TASKS.items() if tier in (None, task.tier)]


def task_config(task: TaskConfig | str | None, backend: str) -> TaskConfig:
    """What the adapters build on: a TaskConfig as it is, a registered task's by name (checked to
    run on ``backend``), or the defaults for None."""
    if task is None or isinstance(task, TaskConfig):
        return task or TaskConfig()
    if not isinstance(task, str):
        raise TypeError(
            f"task must be a siege_mj.config.TaskConfig, a task name (siege-mj tasks) or None, "
            f"got {task!r:.60}; task options go in as keywords (n_pursuers=4, "
            "reward={'kind': 'shaped'}, ...)"
        )
    try:
        named = get(task)
    except ConfigError as err:
        if is_distribution(task):  # meant as the start layout
            raise ConfigError(f"{err}; for the start layout: scenarios={task!r}") from None
        raise
    named.check_backend(backend)
    return named.task
