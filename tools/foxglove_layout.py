"""The Foxglove layout shipped in `docs/foxglove-layout.json`, built with foxglove-sdk's layouts:
the map with the robot (truth and estimate) and its path, the camera, a plot of localization
error and the log. `shelterbot trace layout` writes it."""

from __future__ import annotations

from foxglove.layouts import (
    BaseRendererPoseTopicSettings,
    BaseRendererSceneUpdateTopicSettings,
    ImageConfig,
    ImageModeConfig,
    ImagePanel,
    Layout,
    LogConfig,
    LogPanel,
    PlotConfig,
    PlotPanel,
    PlotSeries,
    SplitContainer,
    SplitItem,
    ThreeDeeConfig,
    ThreeDeePanel,
)

from ..sim.recorder import TOPIC_LOCALIZATION_ERROR


def shelterbot_layout() -> Layout:
    """The layout: the 3D map on the left; the camera, the error plot and the log on the right."""
    topics = {
        "/sim/scene": BaseRendererSceneUpdateTopicSettings(visible=True),
        "/sim/pose": BaseRendererPoseTopicSettings(visible=True, type="arrow", color="#2e7d32"),
        "/localization/pose": BaseRendererPoseTopicSettings(visible=True, type="arrow", color="#1565c0"),
    }
    world = ThreeDeePanel(title="map", config=ThreeDeeConfig(topics=topics, follow_tf="map", follow_mode="follow-none"))
    camera = ImagePanel(title="camera", config=ImageConfig(image_mode=ImageModeConfig(image_topic="/camera/image")))
    error = PlotPanel(
        title="localization error",
        config=PlotConfig(
            paths=[
                PlotSeries(value=f"{TOPIC_LOCALIZATION_ERROR}.error_m", label="position error (m)", enabled=True),
            ],
            show_legend=True,
            x_axis_val="timestamp",
        ),
    )
    log = LogPanel(title="log", config=LogConfig(topic_to_render="/log", min_log_level=1))
    right = SplitContainer(
        direction="column",
        items=[SplitItem(content=camera), SplitItem(content=error), SplitItem(content=log)],
    )
    return Layout(
        content=SplitContainer(
            direction="row", items=[SplitItem(proportion=3, content=world), SplitItem(proportion=2, content=right)]
        )
    )


def layout_json() -> str:
    """The layout as Foxglove imports it (Layouts -> Import from file)."""
    return shelterbot_layout().to_json() + "\n"
