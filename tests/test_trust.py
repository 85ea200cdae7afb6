"""Someone else's SB3 zip runs no code unless trusted (``--trust-checkpoint`` / ``trust=True``).

The poisoned zip is a real SB3 zip whose ``data`` JSON has one cloudpickled entry replaced by a
pickle that creates a marker file when it is unpickled; the refusals must come before any of it
is read, and the poison must really fire when the zip is loaded (else the test proves nothing).
"""

from __future__ import annotations

import base64
import contextlib
import json
import pathlib
import pickle
import zipfile
from pathlib import Path

import pytest

pytest.importorskip("stable_baselines3")

from siege_mj.cli import main
from siege_mj.config import TaskConfig
from siege_mj.evaluation import policies
from siege_mj.evaluation.policies import SHIPPED_POLICIES, UntrustedCheckpointError

FLAG = "--trust-checkpoint"


class _TouchOnUnpickle:
    """Unpickles as ``Path(marker).touch()``: code that runs merely by loading the pickle."""

    def __init__(self, marker: Path) -> None:
        self.marker = marker

    def __reduce__(self):
        return (pathlib.Path.touch, (pathlib.Path(self.marker),))


def _poison(source: Path, target: Path, marker: Path) -> Path:
    """``source`` (an SB3 zip) with its ``lr_schedule`` entry replaced by the marker pickle."""
    with zipfile.ZipFile(source) as archive:
        entries = {name: archive.read(name) for name in archive.namelist()}
    data = json.loads(entries["data"])
    assert ":serialized:" in data["lr_schedule"]  # SB3 cloudpickles it: the entry to poison
    payload = base64.b64encode(pickle.dumps(_TouchOnUnpickle(marker))).decode()
    data["lr_schedule"] = {":type:": "<class 'function'>", ":serialized:": payload}
    entries["data"] = json.dumps(data).encode()
    with zipfile.ZipFile(target, "w") as archive:
        for name, content in entries.items():
            archive.writestr(name, content)
    return target


@pytest.fixture(scope="module")
def real_zip(tmp_path_factory) -> Path:
    """A tiny untrained SB3 SAC saved as a zip."""
    import gymnasium as gym
    from stable_baselines3 import SAC

    import siege_mj.envs  # noqa: F401  (registers the environments)

    env = gym.make("siege_mj/SiegeKinematic-v0")
    model = SAC("MlpPolicy", env, policy_kwargs={"net_arch": [8]}, buffer_size=10, device="cpu")
    path = tmp_path_factory.mktemp("sb3") / "model.zip"
    model.save(path)
    return path


@pytest.fixture
def evil(real_zip, tmp_path) -> tuple[Path, Path]:
    """(the poisoned zip, the marker its unpickling creates)."""
    marker = tmp_path / "pwned"
    return _poison(real_zip, tmp_path / "evil.zip", marker), marker


def test_the_poison_runs_when_sb3_loads_the_zip(evil):
    from stable_baselines3 import SAC

    path, marker = evil
    with contextlib.suppress(Exception):  # the poisoned entry may break the load after it ran
        SAC.load(path, device="cpu")
    assert marker.exists()


def test_the_poison_runs_with_the_flag(evil, capsys):
    path, marker = evil
    main(["eval", str(path), "--episodes", "1", "--backend", "kinematic", "--no-progress", FLAG])
    assert marker.exists()
    err = capsys.readouterr().err
    assert str(path) in err and "warning" in err


def _commands(path: Path, out: Path) -> dict[str, list[str]]:
    evil = str(path)
    bench = ["bench", "--algos", f"traditional,{evil}", "--episodes", "1", "--no-video"]
    gap = ["gap", evil, "--episodes", "1", "--frictions", "1", "--latencies", "0"]
    return {
        "eval": ["eval", evil, "--episodes", "1"],
        "bench": [*bench, "--out", str(out / "bench")],
        "render": ["render", evil, "--out", str(out / "x.mp4"), "--max-frames", "2"],
        "gap": [*gap, "--out", str(out / "gap")],
    }


@pytest.mark.parametrize("command", ["eval", "bench", "render", "gap"])
def test_the_cli_refuses_an_sb3_zip_without_the_flag(evil, tmp_path, capsys, command):
    path, marker = evil
    assert main(_commands(path, tmp_path)[command]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and FLAG in err and str(path) in err
    assert "Traceback" not in err
    assert not marker.exists()


def test_the_python_loaders_refuse_an_sb3_zip_without_trust(evil):
    from siege_mj.evaluation.runner import evaluate
    from siege_mj.reporting.bench import run_bench, select_algorithms
    from siege_mj.reporting.video import record_policies
    from siege_mj.sim2real.gap import robustness

    path, marker = evil
    task = TaskConfig()
    calls = [
        lambda: policies.resolve_policy(path, task),
        lambda: policies.load_checkpoint(path, task),
        lambda: policies.load_sb3_policy(path, task),
        lambda: policies.load_sb3_model(path, object),
        lambda: evaluate(str(path), task, "kinematic", [0], progress=False),
        lambda: select_algorithms(["traditional", str(path)]),
        lambda: run_bench(path.parent / "bench", [str(path)], episodes=1, video=False),
        lambda: record_policies([str(path)], 0, task, "kinematic"),
        lambda: robustness(str(path), task, [1.0], [0.0], episodes=1, progress=False),
    ]
    for call in calls:
        with pytest.raises(UntrustedCheckpointError, match=FLAG):
            call()
    assert not marker.exists()


def test_every_shipped_policy_resolves_without_trust_and_without_unpickling(monkeypatch):
    import cloudpickle

    def refuse(*args, **kwargs):
        raise AssertionError("a shipped policy must load without unpickling")

    # What SB3's loader uses; torch.load(weights_only=True) has its own restricted unpickler.
    monkeypatch.setattr(pickle, "loads", refuse)
    monkeypatch.setattr(pickle, "load", refuse)
    monkeypatch.setattr(cloudpickle, "loads", refuse)
    assert SHIPPED_POLICIES
    for name in SHIPPED_POLICIES:
        assert isinstance(policies.resolve_policy(name, TaskConfig()), policies.SB3Policy)


# -- signed policy files: the JSON sidecar is covered too (issue 25) --------------------------

_AGENT_FILES = sorted(
    [
        *Path(__file__).resolve().parents[1].glob("baselines/checkpoints/*.agent.pt"),
        *Path(__file__).resolve().parents[1].glob("baselines/init/*.agent.pt"),
    ]
)


def _copy_agent(tmp_path: Path, name: str = "team_ppo") -> tuple[Path, dict]:
    from siege_mj.evaluation.policies import SHIPPED_AGENT_POLICIES

    source = SHIPPED_AGENT_POLICIES[name]
    weights = tmp_path / f"{name}.agent.pt"
    weights.write_bytes(source.read_bytes())
    metadata = json.loads(source.with_name(f"{name}.agent.json").read_text())
    return weights, metadata


def _write(weights: Path, metadata: dict, suffix: str = ".agent.json") -> None:
    stem = weights.name.removesuffix(".agent.pt").removesuffix(".policy.pt")
    weights.with_name(stem + suffix).write_text(json.dumps(metadata))


def test_every_shipped_file_is_signed_and_loads():
    from siege_mj.algorithms.policy_file import FORMAT, load_policy_file
    from siege_mj.evaluation.shared import FORMAT as AGENT_FORMAT
    from siege_mj.evaluation.shared import load_agent_actor
    from siege_mj.files import file_signature

    assert len(_AGENT_FILES) >= 6 and len(SHIPPED_POLICIES) >= 3
    for weights in SHIPPED_POLICIES.values():
        _, metadata = load_policy_file(weights)
        assert metadata["format"] == FORMAT
        assert metadata["signature"] == file_signature(weights, metadata)
    for weights in _AGENT_FILES:
        _, metadata = load_agent_actor(weights)
        assert metadata["format"] == AGENT_FORMAT
        assert metadata["signature"] == file_signature(weights, metadata)


def test_an_edited_sidecar_is_refused_by_name(tmp_path):
    """The reader's edit: the action space widened to [-100, 100] (17 % success, exit 0)."""
    from siege_mj.algorithms.policy_file import PolicyFileError, load_policy_file

    source = SHIPPED_POLICIES["sac"]
    weights = tmp_path / "sac.policy.pt"
    weights.write_bytes(source.read_bytes())
    metadata = json.loads(source.with_name("sac.policy.json").read_text())
    metadata["action_space"]["low"] = [-100.0] * 6
    metadata["action_space"]["high"] = [100.0] * 6
    _write(weights, metadata, ".policy.json")
    with pytest.raises(PolicyFileError, match=r"sac\.policy\.json: 'signature' does not match"):
        load_policy_file(weights)
    # re-signed on purpose, the field is still checked against the env's action space
    from siege_mj.files import sign

    _write(weights, sign(weights, metadata), ".policy.json")
    with pytest.raises(PolicyFileError, match=r"action_space must be \[-1, 1\]"):
        load_policy_file(weights)


@pytest.mark.parametrize(
    ("change", "message"),
    [
        (lambda m: m["actor"].update(hidden=65), r"'signature' does not match"),
        (lambda m: m["trained_on"].update(seed=1), r"'signature' does not match"),
        (lambda m: m.pop("signature"), r"'signature' must be a JSON string, got None"),
        (lambda m: m.update(format="siege_mj.agent_actor/1"), r"is unsigned.*--resign"),
        (lambda m: m.update(format="other/9"), r"'format' must be 'siege_mj\.agent_actor/2'"),
    ],
)
def test_an_edited_agent_sidecar_is_refused_by_name(tmp_path, change, message):
    from siege_mj.evaluation.shared import AgentFileError, load_agent_actor

    weights, metadata = _copy_agent(tmp_path)
    change(metadata)
    _write(weights, metadata)
    with pytest.raises(AgentFileError, match=message) as error:
        load_agent_actor(weights)
    assert str(tmp_path) in str(error.value)


def test_resign_migrates_an_unsigned_file_without_touching_its_weights(tmp_path):
    from siege_mj.evaluation.shared import load_agent_actor, resign

    weights, metadata = _copy_agent(tmp_path)
    before = weights.read_bytes()
    old = {k: v for k, v in metadata.items() if k != "signature"}
    old["format"] = "siege_mj.agent_actor/1"
    _write(weights, old)
    resign(weights)
    _actor, loaded = load_agent_actor(weights)
    assert weights.read_bytes() == before and loaded["signature"] == metadata["signature"]


@pytest.mark.parametrize(
    ("path", "value", "message"),
    [
        (("actor", "embedding"), -3, r"actor\.embedding must be in \[1, 65536\] \(a layer width\)"),
        (("actor", "embedding"), 64.5, r"actor\.embedding: expected int, got 64\.5"),
        (("actor", "hidden"), 65_536, r"actor\.hidden = 65536 exceeds the weights' largest"),
        (("actor", "squash"), "relu", r"actor\.squash must be one of"),
        (("actor", "bogus"), 1, r"actor: unknown key 'bogus'"),
        (("actor",), None, r"'actor' must be a JSON object, got None"),
        (("actor", "safety", "keep_distance_m"), 1e300, r"keep_distance_m must be in \(0, 10\]"),
        (("actor", "safety", "horizon_s"), 0, r"actor\.safety\.horizon_s must be in \(0, 60\]"),
        (("actor", "safety", "own_features"), 6, r"must equal actor\.own_features"),
        (("weights_sha256",), "ab", r"'weights_sha256' must be a sha256"),
        (("command",), 3, r"'command' must be a JSON string"),
        (("extra",), 3, r"unknown key 'extra'"),
    ],
)
def test_every_agent_field_is_checked_with_its_range(tmp_path, path, value, message):
    """Signed on purpose (the check after the signature): the key and its range are named."""
    from siege_mj.evaluation.shared import AgentFileError, load_agent_actor
    from siege_mj.files import sign

    weights, metadata = _copy_agent(tmp_path)
    table = metadata
    for key in path[:-1]:
        table = table[key]
    table[path[-1]] = value
    if path == ("weights_sha256",):
        metadata = {**metadata}
    _write(weights, sign(weights, metadata))
    if path == ("weights_sha256",):  # the checksum itself: caught before, as a mismatch
        message = r"does not match the checksum"
    with pytest.raises(AgentFileError, match=message) as error:
        load_agent_actor(weights)
    assert str(tmp_path) in str(error.value)


def test_a_missing_actor_key_is_named(tmp_path):
    from siege_mj.evaluation.shared import AgentFileError, load_agent_actor
    from siege_mj.files import sign

    weights, metadata = _copy_agent(tmp_path)
    del metadata["actor"]["hidden"]
    _write(weights, sign(weights, metadata))
    with pytest.raises(AgentFileError, match=r"agent\.json: actor: missing key 'hidden'"):
        load_agent_actor(weights)


def test_an_empty_weights_file_with_its_checksum_is_named(tmp_path):
    """torch.load's EOFError on an empty file whose recorded sha256 matches: one line, the file."""
    import hashlib

    from siege_mj.evaluation.shared import AgentFileError, load_agent_actor
    from siege_mj.files import sign

    weights, metadata = _copy_agent(tmp_path)
    weights.write_bytes(b"")
    metadata["weights_sha256"] = hashlib.sha256(b"").hexdigest()
    _write(weights, sign(weights, metadata))
    with pytest.raises(AgentFileError, match=r"team_ppo\.agent\.pt: cannot load the actor weights"):
        load_agent_actor(weights)


def test_a_safety_layer_that_forbids_capture_is_refused_for_the_task(tmp_path):
    """keep_distance_m beyond the widest spacing in the capture band (1e300 ended every episode
    too_far); the shipped 0.24 m fits n = 3..6."""
    from siege_mj.evaluation.policies import PolicyError, load_agent_policy
    from siege_mj.files import sign

    weights, metadata = _copy_agent(tmp_path)
    _write(weights, metadata)
    for n in (3, 6):
        load_agent_policy(weights, TaskConfig(n_pursuers=n))
    metadata["actor"]["safety"]["keep_distance_m"] = 0.6
    _write(weights, sign(weights, metadata))
    with pytest.raises(PolicyError, match=r"keep_distance_m = 0\.6 m must be < 0\.5196 m"):
        load_agent_policy(weights, TaskConfig(n_pursuers=3))


def test_bench_takes_an_agent_file_without_the_flag():
    """team_ppo's own .agent.pt (a torch zip) is not an SB3 zip: bench runs it as eval does."""
    from siege_mj.reporting.bench import select_algorithms

    path = str(_AGENT_FILES[0])
    assert not policies.is_sb3_zip(path) and zipfile.is_zipfile(path)
    algorithms, _ = select_algorithms([path], trust=False)
    assert algorithms[0].ref == path
