"""Block detection as real frames need it: every block, not one per colour; stripes, balls, skin-like
regions and colour casts; the `vision detect` and `vision score` commands."""

import json
from pathlib import Path

import cv2
import numpy as np
import pytest
from typer.testing import CliRunner

from shelterbot.behaviours.skills.block_detection import detect_blocks
from shelterbot.hal.profiles import load_profile
from shelterbot.tools.cli import app

RSS = load_profile("rss2015")
REAL = Path(__file__).resolve().parents[2] / "shared" / "reference" / "real-frames" / "truth.json"
RED, GREEN, BLUE = (200, 30, 35), (40, 150, 60), (30, 60, 190)
runner = CliRunner()


def floor(width: int = 160, height: int = 120, seed: int = 1) -> np.ndarray:
    """A grey floor with sensor noise, RGB."""
    rng = np.random.default_rng(seed)
    image = np.full((height, width, 3), (100, 96, 92), np.float32) + rng.normal(0, 3, (height, width, 3))
    return np.clip(image, 0, 255).astype(np.uint8)


def detect(rgb: np.ndarray):
    return detect_blocks(rgb, None, RSS.camera, RSS.vision)


def test_two_blocks_of_one_colour_are_both_reported():
    image = floor()
    cv2.rectangle(image, (30, 70), (49, 89), RED, -1)
    cv2.rectangle(image, (100, 75), (117, 92), RED, -1)
    found = detect(image)
    assert [d.colour for d in found] == ["red", "red"]
    boxes = sorted(d.box for d in found)
    for box, drawn in zip(boxes, [(30, 70, 50, 90), (100, 75, 118, 93)], strict=True):
        assert all(abs(a - b) <= 2 for a, b in zip(box, drawn, strict=True))  # the blur widens a blob by a pixel


def test_a_wall_stripe_and_tape_are_not_blocks():
    image = floor()
    cv2.rectangle(image, (0, 30), (159, 45), BLUE, -1)  # a stripe from side to side
    cv2.line(image, (20, 110), (70, 80), BLUE, 3)  # tape on the floor
    assert detect(image) == []


def test_a_ball_without_depth_is_not_a_block_but_a_cube_face_is():
    image = floor()
    cv2.circle(image, (40, 80), 12, GREEN, -1, lineType=cv2.LINE_AA)
    cv2.rectangle(image, (100, 68), (123, 91), GREEN, -1)
    found = detect(image)
    assert len(found) == 1 and abs(found[0].box[0] - 100) <= 2


def test_a_faint_region_of_a_block_hue_is_not_a_block():
    """Skin or wood: a large low-saturation region of a warm hue with a more saturated patch in it."""
    image = floor()
    cv2.rectangle(image, (20, 50), (120, 110), (190, 140, 120), -1)  # skin-like, S about 95
    cv2.rectangle(image, (60, 70), (75, 85), (200, 90, 70), -1)  # a redder patch within
    assert detect(image) == []


def test_a_colour_cast_does_not_turn_red_orange():
    image = floor()
    cv2.rectangle(image, (60, 70), (81, 91), (190, 40, 30), -1)
    warm = np.clip(image.astype(np.float32) * (1.0, 1.25, 0.8), 0, 255).astype(np.uint8)  # a warm light
    assert [d.colour for d in detect(warm)] == ["red"]


def test_vision_detect_reports_boxes_in_the_input_pixels_and_annotates(tmp_path):
    image = floor(320, 240)
    cv2.rectangle(image, (60, 140), (99, 179), RED, -1)
    path = tmp_path / "frame.png"
    cv2.imwrite(str(path), cv2.cvtColor(image, cv2.COLOR_RGB2BGR))
    result = runner.invoke(app, ["vision", "detect", str(path), "--json", "--annotate", str(tmp_path / "out")])
    assert result.exit_code == 0, result.output
    line = json.loads(result.stdout.strip())
    assert (line["width"], line["height"]) == (320, 240)
    (block,) = line["blocks"]
    assert block["colour"] == "red" and block["distance_m"] > 0
    assert all(abs(a - b) <= 2 for a, b in zip(block["box"], (60, 140, 100, 180), strict=True))
    assert (tmp_path / "out" / "frame.detected.png").is_file()
    again = runner.invoke(app, ["vision", "detect", str(path), "--annotate", str(tmp_path / "out")])
    assert again.exit_code == 2 and "--force" in again.stderr  # an existing copy is not replaced


def test_vision_detect_refuses_what_is_not_an_image(tmp_path):
    bad = tmp_path / "notes.png"
    bad.write_text("not an image")
    result = runner.invoke(app, ["vision", "detect", str(bad)])
    assert result.exit_code == 2 and "not an image" in result.stderr and "Traceback" not in result.output


@pytest.mark.skipif(not REAL.exists(), reason="the real frames live in ../shared/reference")
def test_real_frames_score_well_above_the_first_detector():
    """On the shared real frames the first detector scored precision 0.46, recall 0.55, 9/22 empty."""
    result = runner.invoke(app, ["vision", "score", str(REAL), "--json"])
    assert result.exit_code == 0, result.output
    score = json.loads(result.stdout)
    clean, empty = (int(x) for x in score["empty_frames_clean"].split("/"))
    assert score["precision"] >= 0.7 and score["recall"] >= 0.8 and clean >= 0.8 * empty
    assert score["red_orange_confusion"] <= 0.05


def test_colour_seen_through_a_cubes_hole_is_not_another_block():
    image = floor()
    cv2.rectangle(image, (50, 60), (89, 99), GREEN, -1)
    cv2.circle(image, (70, 80), 5, RED, -1)  # the red block behind, through the hole
    assert [d.colour for d in detect(image)] == ["green"]


def test_a_block_in_a_bottom_corner_is_found_but_a_stripe_cut_by_the_side_is_not():
    """Turning towards a block beside it, the robot sees it cut by the side and the bottom of the frame."""
    near = floor()
    cv2.rectangle(near, (0, 103), (29, 119), GREEN, -1)
    assert [d.colour for d in detect(near)] == ["green"]
    stripe = floor()
    cv2.rectangle(stripe, (110, 40), (159, 55), BLUE, -1)
    assert detect(stripe) == []


def test_two_touching_blocks_of_one_colour_split_at_their_neck_but_a_band_does_not():
    image = floor()
    box = np.array([[40, 70], [62, 68], [64, 92], [42, 94]])  # two cubes, each turned a little, touching
    cv2.fillPoly(image, [box, box + np.array([24, 2])], RED)
    found = detect(image)
    assert sorted(d.colour for d in found) == ["red", "red"], [d.box for d in found]
    assert found[0].box[2] <= found[1].box[0] + 2 or found[1].box[2] <= found[0].box[0] + 2  # side by side
    band = floor()
    cv2.rectangle(band, (40, 70), (99, 93), RED, -1)  # as wide, no neck: one thing
    assert len(detect(band)) <= 1


def test_a_piece_of_a_wall_stripe_seen_past_something_in_front_is_not_a_block():
    image = floor()
    cv2.rectangle(image, (0, 30), (70, 46), BLUE, -1)  # the stripe goes behind a white card...
    cv2.rectangle(image, (71, 30), (100, 60), (225, 225, 220), -1)
    cv2.rectangle(image, (104, 37), (108, 42), BLUE, -1)  # ...shows past it...
    cv2.rectangle(image, (109, 28), (118, 50), (225, 225, 220), -1)  # ...behind a post...
    cv2.rectangle(image, (119, 30), (159, 46), BLUE, -1)  # ...and goes on to the side
    assert detect(image) == []
    cv2.rectangle(image, (104, 70), (111, 77), BLUE, -1)  # a block on the floor below it is one
    assert [d.box[1] >= 68 for d in detect(image)] == [True]
