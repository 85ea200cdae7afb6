"""Headless video: recording, drawing, the mp4 round trip, grids, the render CLI, GL errors."""

from __future__ import annotations

import numpy as np
import pytest

from siege_mj.cli import main
from siege_mj.config import TaskConfig
from siege_mj.evaluation.runner import evaluate
from siege_mj.reporting.video import (
    SceneRenderer,
    VideoError,
    camera_track,
    parse_size,
    read_video,
    record_policies,
    render_grid,
    render_recordings,
    tile_frames,
    write_video,
)
from siege_mj.sim.rendering import RenderingUnavailableError
from siege_mj.sim.scene import TARGET_COLOUR, vehicle_colour

PAPER = TaskConfig(scenarios="paper")
SIZE = (240, 180)


def colour_fraction(frames: np.ndarray, rgb: tuple[float, float, float], tol: int = 40) -> float:
    """Fraction of pixels within ``tol`` (per channel) of the colour ``rgb`` in [0, 1]."""
    target = np.array(rgb) * 255
    close = np.all(np.abs(frames.astype(int) - target) <= tol, axis=-1)
    return float(close.mean())


@pytest.mark.parametrize("backend", ["kinematic", "mujoco"])
def test_rendered_video_decodes_with_frames_size_and_content(tmp_path, backend):
    recordings = record_policies(["traditional"], 0, PAPER, backend)
    frames = render_recordings(recordings, SIZE, max_frames=15)
    path = write_video(tmp_path / "episode.mp4", frames, fps=10)

    video, fps = read_video(path)
    assert video.shape == (15, SIZE[1], SIZE[0], 3)
    assert fps == pytest.approx(10)
    for frame in video:  # not blank: texture, vehicles and overlay give contrast
        assert frame.std() > 20
    # The vehicles' colours appear after encoding: the target's red and pursuer 0's blue.
    assert colour_fraction(video, TARGET_COLOUR) > 5e-4
    assert colour_fraction(video, vehicle_colour("pursuer0")) > 5e-4
    # The group moves, so the frames change.
    assert np.abs(video[-1].astype(int) - video[0].astype(int)).mean() > 2


def test_frames_without_vehicles_lack_the_target_red(tmp_path):
    """The colour check above can fail: a frame with the target off-screen has no red blob."""
    recordings = record_policies(["traditional"], 0, PAPER, "kinematic")
    recording = recordings[0]
    with SceneRenderer(recording.vehicles, *SIZE) as renderer:
        far_away = [recording.poses[0, -1, 0] + 20.0, recording.poses[0, -1, 1], 0.6]
        frame = renderer.frame(recording, 0, far_away)
        near = renderer.frame(recording, 0, camera_track(recording, SIZE[0] / SIZE[1])[0])
    # Only the overlay's thin band legend remains; the target's red blob is gone.
    assert colour_fraction(frame[None], TARGET_COLOUR) < 0.2 * colour_fraction(
        near[None], TARGET_COLOUR
    )


def test_recording_matches_evaluate():
    task = TaskConfig(scenarios="random")
    recording = record_policies(["traditional"], 4, task, "kinematic")[0]
    expected = evaluate("traditional", task, "kinematic", [4], progress=False).per_episode[0]
    assert recording.record == expected
    assert recording.n_frames == expected["steps"] + 1
    assert recording.poses.shape == (expected["steps"] + 1, 4, 3)


def test_camera_keeps_every_vehicle_in_view_below_the_panel():
    recording = record_policies(["traditional"], 2, TaskConfig(scenarios="random"), "kinematic")[0]
    with SceneRenderer(recording.vehicles, *SIZE) as renderer:
        reserved = renderer.panel_fraction(recording.n_pursuers)
        track = camera_track(recording, SIZE[0] / SIZE[1], top_reserved=reserved)
        for k in range(recording.n_frames):
            for x, y, _ in recording.poses[k]:
                col, row = renderer.project(track[k], x, y)
                assert 0 <= col <= SIZE[0]
                assert reserved * SIZE[1] <= row <= SIZE[1]


def test_grid_holds_the_last_frame_of_shorter_episodes():
    short = np.full((3, 20, 30, 3), 10, np.uint8)
    long = np.full((5, 20, 30, 3), 200, np.uint8)
    short[-1] = 77
    grid = tile_frames([short, long], gap=2)
    assert grid.shape == (5, 20, 62, 3)
    assert (grid[4, :, :30] == 77).all()  # held last frame
    assert (grid[4, :, 32:] == 200).all()
    assert (grid[:, :, 30:32] == 40).all()  # the gap


def test_render_grid_size_and_identical_start():
    frames, recordings = render_grid(
        ["traditional", "traditional"],
        seed=1,
        task_config=PAPER,
        backend="kinematic",
        tile_size=(160, 120),
        max_frames=4,
    )
    assert frames.shape == (4, 120, 2 * 160 + 2, 3)
    np.testing.assert_array_equal(recordings[0].poses[0], recordings[1].poses[0])


def test_render_cli_writes_mp4_and_still(tmp_path, capsys):
    out = tmp_path / "clip.mp4"
    still = tmp_path / "last.png"
    rc = main(
        [
            "render",
            "traditional",
            "--backend",
            "kinematic",
            "--size",
            "160x120",
            "--max-frames",
            "6",
            "--hold",
            "0.5",
            "--out",
            str(out),
            "--still",
            str(still),
        ]
    )
    assert rc == 0
    video, _ = read_video(out)
    assert video.shape == (6 + 5, 120, 160, 3)
    assert still.stat().st_size > 0
    assert "traditional: captured" in capsys.readouterr().out


def test_render_cli_unknown_policy_exits_2(tmp_path, capsys):
    rc = main(["render", "no_such_policy", "--out", str(tmp_path / "x.mp4")])
    assert rc == 2
    err = capsys.readouterr().err
    assert "unknown policy 'no_such_policy'" in err
    assert not (tmp_path / "x.mp4").exists()


def test_render_cli_bad_size_exits_2(capsys):
    assert main(["render", "traditional", "--size", "161x120"]) == 2
    assert "even" in capsys.readouterr().err


@pytest.mark.parametrize("text", ["480", "480x", "axb", "481x360", "32x32"])
def test_parse_size_rejects(text):
    with pytest.raises(VideoError):
        parse_size(text)


def test_gl_failure_names_mujoco_gl(monkeypatch, capsys, tmp_path):
    import mujoco  # here, not at the top: siege_mj must pick MUJOCO_GL before mujoco loads

    def no_context(*args, **kwargs):
        raise mujoco.FatalError("gladLoadGL error")

    monkeypatch.setattr(mujoco, "Renderer", no_context)
    with pytest.raises(RenderingUnavailableError, match="MUJOCO_GL"):
        SceneRenderer(("pursuer0", "pursuer1", "pursuer2", "target"), *SIZE)
    with pytest.raises(SystemExit) as exit_info:
        main(["render", "traditional", "--backend", "kinematic", "--out", str(tmp_path / "x.mp4")])
    assert exit_info.value.code == 2
    err = capsys.readouterr().err
    assert "MUJOCO_GL" in err and "osmesa" in err.lower()
