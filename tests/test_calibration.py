"""The calibration procedures: sonar against the board emulator over a pty, vision headless from
a folder of rendered frames with masks, servo through the command line with typed answers. Each
writes a profile file that loads and carries the new figures."""

import math
import subprocess
import sys
import time

import cv2
import numpy as np
import pytest
from test_board import Emulator

from shelterbot.behaviours.skills.block_detection import detect_blocks
from shelterbot.hal.profiles import load_profile
from shelterbot.hal.serial_backend import make_serial_hal
from shelterbot.hal.sim import make_sim_hal
from shelterbot.maps.model import ArenaMap, Block, Bounds, Pose
from shelterbot.sim.arm import pulse_to_angle
from shelterbot.tools.calibrate import calibrate_sonar, save_profile

CLI = [sys.executable, "-m", "shelterbot.tools.cli"]
RSS = load_profile("rss2015")
WALL_X = 3.0
ROOM = f"""name: sonar-calibration
bounds: {{xmin: 0.0, ymin: 0.0, xmax: {WALL_X}, ymax: 2.0}}
start: {{x: 2.0, y: 1.0, theta: 0.0}}
sites: [{{x: 0.5, y: 0.5}}]
"""


def test_sonar_calibration_against_the_emulator_fits_the_conversion_and_writes_the_profile(tmp_path):
    arena = tmp_path / "room.yaml"
    arena.write_text(ROOM)
    board = Emulator("--map", str(arena), "--seed", "4")
    try:
        hal = make_serial_hal(f"serial:{board.path}", RSS)
        front = next(m for m in RSS.sonars if m.name == "front_left")

        def ask(prompt: str) -> str:  # the operator measures the distance with a tape: here, the truth
            if len(asked) == 4:
                return ""
            asked.append(prompt)
            seen = len(board.truths())
            deadline = time.monotonic() + 5
            while len(board.truths()) == seen and time.monotonic() < deadline:  # a truth taken now
                time.sleep(0.05)
            _, x, _, _ = board.truths()[-1]
            return f"{WALL_X - (x + front.x):.3f}"

        asked: list[str] = []
        said: list[str] = []
        try:
            calibrated = calibrate_sonar(
                hal, RSS, ask, said.append, ("front_left", "front_right"), samples=10, drive_step=0.15
            )
        finally:
            hal.close()
    finally:
        board.close()
    sonar = calibrated.sonar
    assert len(asked) == 4 and "measured distance" in asked[0]
    assert sonar.scale == pytest.approx(1.0, abs=0.05) and abs(sonar.offset) < 0.05
    assert sonar.noise_sd < 0.05 and sonar.min_range < 0.8
    out = tmp_path / "robot.yaml"
    save_profile(calibrated, out)
    again = load_profile(str(out))
    assert again.sonar == sonar and again.arm == RSS.arm


def calibrate_vision(profile_file, folder) -> subprocess.CompletedProcess:
    """`shelterbot calibrate vision --profile FILE --images FOLDER`, as a user runs it."""
    return subprocess.run(
        [*CLI, "calibrate", "vision", "--profile", str(profile_file), "--images", str(folder)],
        capture_output=True,
        text=True,
        timeout=120,
    )


def _render(blocks, seed=0):
    arena = ArenaMap(bounds=Bounds(xmin=0, ymin=0, xmax=5, ymax=3), start=Pose(x=1.0, y=1.5), blocks=blocks)
    return make_sim_hal(arena, RSS, seed).devices["camera"].read().rgb


def test_vision_calibration_from_a_folder_of_frames_and_masks_finds_the_blocks_again(tmp_path):
    """Masks come from rendering each scene with and without its block: the pixels that changed."""
    cam = 1.0 + RSS.camera.x
    folder = tmp_path / "samples"
    folder.mkdir()
    for i, (colour, distance, bearing) in enumerate([("red", 0.9, 0.1), ("blue", 1.3, -0.15), ("red", 1.6, 0.0)]):
        block = Block(x=cam + distance * math.cos(bearing), y=1.5 + distance * math.sin(bearing), colour=colour)
        with_block, without = _render([block], i), _render([], i)
        mask = (np.abs(with_block.astype(int) - without.astype(int)).sum(axis=2) > 60).astype(np.uint8) * 255
        cv2.imwrite(str(folder / f"frame{i}.png"), cv2.cvtColor(with_block, cv2.COLOR_RGB2BGR))
        cv2.imwrite(str(folder / f"frame{i}.{colour}.png"), mask)
    profile_file = tmp_path / "robot.yaml"
    done = calibrate_vision(profile_file, folder)
    assert done.returncode == 0, done.stderr
    assert "red:" in done.stdout and "recall" in done.stdout
    profile = load_profile(str(profile_file))
    assert profile.vision.colours["red"] != RSS.vision.colours["red"]  # fitted anew
    assert len(profile.vision.colours["red"]) == 2  # red's hue wraps round
    unseen = _render([Block(x=cam + 1.1, y=1.5 + 0.2, colour="red")], 7)
    found = detect_blocks(unseen, None, profile.camera, profile.vision)
    assert [d.colour for d in found] == ["red"]


def test_vision_calibration_without_samples_is_one_clear_error(tmp_path):
    done = subprocess.run(
        [*CLI, "calibrate", "vision", "--profile", str(tmp_path / "p.yaml"), "--images", str(tmp_path)],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert done.returncode == 2 and "no frame with masks" in done.stderr and "Traceback" not in done.stderr


def test_servo_calibration_against_the_emulator_prompts_at_each_pulse_and_writes_the_table(tmp_path):
    board = Emulator("--seed", "5")
    pulses = [700, 1200, 1700, 2200]
    # the operator's protractor: the simulated servo follows the profile's table
    answers = "".join(f"{math.degrees(pulse_to_angle(RSS.arm.shoulder_table, p)):.2f}\n" for p in pulses)
    profile_file = tmp_path / "robot.yaml"
    done = subprocess.run(
        [
            *CLI,
            "calibrate",
            "servo",
            "--profile",
            str(profile_file),
            "--joint",
            "shoulder",
            "--settle",
            "0.3",
            "--hal",
            f"serial:{board.path}",
            "--pulses",
            ",".join(map(str, pulses)),
        ],
        input=answers,
        capture_output=True,
        text=True,
        timeout=120,
    )
    board.close()
    assert done.returncode == 0, done.stderr
    assert done.stdout.count("its angle in degrees") == 4
    assert [f"servo shoulder {p} us" in " ".join(board.lines) for p in pulses] == [True] * 4  # the board moved
    table = load_profile(str(profile_file)).arm.shoulder_table
    assert [p for p, _ in table] == pulses
    for p, angle in table:
        assert angle == pytest.approx(pulse_to_angle(RSS.arm.shoulder_table, p), abs=1e-3)


def _frame_with_mask(folder, name, colour, rgb_box, seed=0, floor=(100, 96, 92)):
    """A grey floor with one painted square; its mask; written as NAME.png and NAME.COLOUR.png."""
    rng = np.random.default_rng(seed)
    image = np.clip(np.full((120, 160, 3), floor, np.float32) + rng.normal(0, 3, (120, 160, 3)), 0, 255)
    image = image.astype(np.uint8)
    mask = np.zeros((120, 160), np.uint8)
    cv2.rectangle(image, (60, 70), (83, 93), rgb_box, -1)
    cv2.rectangle(mask, (60, 70), (83, 93), 255, -1)
    cv2.imwrite(str(folder / f"{name}.png"), cv2.cvtColor(image, cv2.COLOR_RGB2BGR))
    cv2.imwrite(str(folder / f"{name}.{colour}.png"), mask)


def test_vision_calibration_takes_dotted_frame_names_and_prints_held_out_figures_without_warnings(tmp_path):
    for k in range(4):
        _frame_with_mask(tmp_path, f"6.14{k}", "green", (40, 150 + 5 * k, 60), seed=k)  # '6.140' is a frame
    profile_file = tmp_path / "robot.yaml"
    done = calibrate_vision(profile_file, tmp_path)
    assert done.returncode == 0, done.stderr
    assert "4-fold held out: precision 1.00, recall 1.00" in done.stdout
    assert "Warning" not in done.stderr and "warning" not in done.stdout.lower()
    assert load_profile(str(profile_file)).vision.colours["green"] != RSS.vision.colours["green"]


def test_vision_calibration_refuses_thresholds_that_take_in_the_floor_and_writes_nothing(tmp_path):
    for k in range(3):  # the "block" marked is the floor's own green-grey: no threshold can keep it apart
        _frame_with_mask(tmp_path, f"floor{k}", "green", (88, 104, 94), seed=k, floor=(88, 104, 94))
    profile_file = tmp_path / "robot.yaml"
    done = calibrate_vision(profile_file, tmp_path)
    assert done.returncode == 2 and "[takes-background]" in done.stderr, done.stderr
    assert not profile_file.exists() and not list(tmp_path.glob("*.yaml"))
