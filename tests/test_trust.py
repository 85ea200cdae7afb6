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
