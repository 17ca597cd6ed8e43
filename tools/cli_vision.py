"""`shelterbot vision detect` and `vision score`: the robot's block detector on image files, run as
the camera path runs it (resized to the profile's camera, no depth unless given)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated, Any

import typer

from ..common.errors import UserError
from .cli_support import fail
from .outputs import claim_folder, claim_output, write_atomically

vision_app = typer.Typer(
    help="The block detector on image files: detections, annotated copies, scores.", no_args_is_help=True
)
ProfileOption = Annotated[str, typer.Option("--profile", help="robot profile: a bundled name or a .yaml file")]
BOX_BGR = {"red": (0, 0, 255), "orange": (0, 140, 255), "yellow": (0, 220, 255), "green": (0, 200, 0)}


def _read_depth(path: Path, width: int, height: int) -> Any:
    """A depth image in metres at the camera's size: .npy (metres) or a 16-bit PNG (millimetres)."""
    import cv2
    import numpy as np

    if path.suffix == ".npy":
        try:
            depth = np.load(path, allow_pickle=False).astype(np.float32)
        except (OSError, ValueError) as exc:
            raise UserError.single(str(path), "bad-depth", f"cannot read the depth image: {exc}") from None
    else:
        raw = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
        if raw is None or raw.ndim != 2 or raw.dtype != np.uint16:
            raise UserError.single(
                str(path), "bad-depth", "a depth image is a 16-bit one-channel PNG in millimetres, or a .npy in metres"
            )
        depth = raw.astype(np.float32) / 1000.0
    if depth.ndim != 2:
        raise UserError.single(str(path), "bad-depth", f"a depth image has one channel, not shape {depth.shape}")
    depth[~np.isfinite(depth) | (depth <= 0)] = np.nan
    return cv2.resize(depth, (width, height), interpolation=cv2.INTER_NEAREST)


def detect_image(path: Path, profile: Any, depth_path: Path | None = None) -> tuple[dict[str, Any], Any]:
    """The detections on one image file, boxes and centroids in its own pixels, and its RGB frame."""
    import cv2

    from ..behaviours.skills.block_detection import detect_blocks
    from .vision_truth import camera_frame

    camera = profile.camera
    original = cv2.imread(str(path), cv2.IMREAD_COLOR) if path.is_file() else None
    if original is None:
        raise UserError.single(str(path), "bad-image", "not an image OpenCV can read (PNG, JPEG, BMP, ...)")
    height, width = original.shape[:2]
    rgb = camera_frame(original, camera.width, camera.height)
    depth = _read_depth(depth_path, camera.width, camera.height) if depth_path else None
    sx, sy = width / camera.width, height / camera.height
    blocks = []
    for d in detect_blocks(rgb, depth, camera, profile.vision):
        x0, y0, x1, y1 = d.box
        blocks.append(
            {
                "colour": d.colour,
                "box": [round(x0 * sx, 1), round(y0 * sy, 1), round(x1 * sx, 1), round(y1 * sy, 1)],
                "centroid": [round((d.u + 0.5) * sx - 0.5, 1), round((d.v + 0.5) * sy - 0.5, 1)],
                "distance_m": round(d.ground_range, 3),
                "confidence": d.confidence,
            }
        )
    return {"image": str(path), "width": width, "height": height, "blocks": blocks}, original


def _annotated_path(folder: Path, image: Path) -> Path:
    return folder / f"{image.stem}.detected.png"


@vision_app.command("detect")
def detect(
    images: Annotated[list[Path], typer.Argument(help="image files (PNG, JPEG, ...)")],
    profile_name: ProfileOption = "rss2015",
    as_json: Annotated[bool, typer.Option("--json", help="one JSON object per image, a line each")] = False,
    annotate: Annotated[
        Path | None, typer.Option(help="folder for copies with the detections drawn (NAME.detected.png)")
    ] = None,
    depth: Annotated[
        list[Path] | None,
        typer.Option(help="depth image of each IMAGE, in order (16-bit PNG in mm, or .npy in metres)"),
    ] = None,
    force: Annotated[bool, typer.Option("--force", help="replace annotated copies that already exist")] = False,
) -> None:
    """Run the robot's block detector on image files as its camera path would. Exit 0, 2 on bad input."""
    import cv2

    from ..hal.profiles import load_profile

    try:
        profile = load_profile(profile_name)
        if profile.vision is None:
            raise UserError.single(profile_name, "no-vision", f"robot profile {profile.name} has no vision section")
        if depth and len(depth) != len(images):
            raise UserError.single("--depth", "bad-depth", f"{len(depth)} depth images for {len(images)} images")
        if annotate is not None:
            claim_folder(annotate, "--annotate")
            for image in images:
                claim_output(_annotated_path(annotate, image), "--annotate", images, force)
        for k, image in enumerate(images):
            result, picture = detect_image(image, profile, depth[k] if depth else None)
            if annotate is not None:
                for b in result["blocks"]:
                    x0, y0, x1, y1 = (round(q) for q in b["box"])
                    colour = BOX_BGR.get(b["colour"], (255, 80, 0))
                    cv2.rectangle(picture, (x0, y0), (x1 - 1, y1 - 1), colour, 2)
                    label = f"{b['colour']} {b['distance_m']:.2f} m"
                    cv2.putText(picture, label, (x0, max(10, y0 - 3)), cv2.FONT_HERSHEY_SIMPLEX, 0.4, colour, 1)
                write_atomically(_annotated_path(annotate, image), lambda tmp, p=picture: cv2.imwrite(str(tmp), p))
            if as_json:
                print(json.dumps(result))
            else:
                found = ", ".join(f"{b['colour']} at {b['distance_m']:.2f} m" for b in result["blocks"]) or "no block"
                print(f"{image}: {found}")
    except UserError as exc:
        raise fail(exc) from None


@vision_app.command("score")
def score(
    truth: Annotated[Path, typer.Argument(help="truth.json of labelled frames (see docs/perception.md)")],
    profile_name: ProfileOption = "rss2015",
    min_px: Annotated[float, typer.Option(help="blocks narrower than this at the camera's size need not be found")] = 8,
    as_json: Annotated[bool, typer.Option("--json", help="print the figures as one JSON object")] = False,
) -> None:
    """Precision, recall, empty frames and red/orange confusion of the detector on labelled frames."""
    from ..behaviours.skills.block_detection import detect_blocks
    from ..hal.profiles import load_profile
    from .vision_truth import Found, load_truth, score_frames

    try:
        profile = load_profile(profile_name)
        frames = load_truth(truth)
        camera, vision = profile.camera, profile.vision

        def detector(rgb: Any) -> list[Found]:
            return [Found(d.colour, d.box) for d in detect_blocks(rgb, None, camera, vision)]

        result = score_frames(frames, detector, camera.width, camera.height, min_px).summary()
    except UserError as exc:
        raise fail(exc) from None
    if as_json:
        print(json.dumps(result))
        return
    print(
        f"{len(frames)} frames: precision {result['precision']:.3f}, recall {result['recall']:.3f}, "
        f"empty frames clean {result['empty_frames_clean']}, red/orange confusion {result['red_orange_confusion']:.1%}"
    )
    for colour, counts in result["by_colour"].items():
        print(f"  {colour}: {counts['tp']} right, {counts['fp']} false, {counts['fn']} missed")


def register(app: typer.Typer) -> None:
    app.add_typer(vision_app, name="vision")
