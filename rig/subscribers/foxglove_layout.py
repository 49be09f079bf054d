"""The Foxglove layout for a run log (and, later, a live run): built with the Foxglove SDK's own
layout classes, written by ``rig layout FILE`` and shipped as ``rig/defaults/foxglove-layout.json``.

Left, the signals against time from ``/signals`` (100 Hz low-passed, every 16th sample): base
acceleration (g), beam velocity (mm/s), beam displacement (mm), drive (V). Middle, the control
loop (target and measured acceleration from ``/control``), the response amplitude against the
excitation from ``/response`` (the sweep's curve, as Figs 5 and 7), and the run's events in the
Log panel (``/log``). Right, the operator's column: the status (``/status``: step, segment,
time left, a hold, the level offset, the outcome), the prompt waiting (``/prompt``) with its
confirm and decline buttons, hold and resume, level -1 dB and +1 dB, and the abort (red). The
buttons call the live view's services; they act only with the run's token in the address
(``rig run --live`` prints it), and each call is logged.
"""

from __future__ import annotations


def layout_json() -> str:
    from foxglove.layouts import (
        Layout,
        LogConfig,
        LogPanel,
        PlotConfig,
        PlotPanel,
        PlotSeries,
        PlotXAxisPath,
        RawMessagesConfig,
        RawMessagesPanel,
        ServiceCallConfig,
        ServiceCallPanel,
        SplitContainer,
        SplitItem,
    )

    def plot(title: str, *series: tuple[str, str], y_label: str = "") -> SplitItem:
        return SplitItem(content=PlotPanel(title=title, config=PlotConfig(
            paths=[PlotSeries(value=path, label=label, enabled=True, timestamp_method="receiveTime")
                   for path, label in series],
            show_legend=True, x_axis_val="timestamp", y_axis_label=y_label)))

    signals = SplitContainer(direction="column", items=[
        plot("base acceleration", ("/signals.base_acceleration_g", "base acceleration (g)"),
             y_label="g"),
        plot("beam velocity", ("/signals.beam_velocity_mm_s", "beam velocity (mm/s)"),
             y_label="mm/s"),
        plot("beam displacement", ("/signals.beam_displacement_mm", "displacement (mm)"),
             y_label="mm"),
        plot("drive", ("/signals.drive_v", "drive (V)"), y_label="V"),
    ])
    response = SplitItem(content=PlotPanel(title="response against excitation", config=PlotConfig(
        paths=[PlotSeries(value="/response.velocity_amplitude_mm_s", label="velocity (mm/s)",
                          enabled=True, show_line=False)],
        x_axis_val="custom", x_axis_path=PlotXAxisPath(value="/response.excitation_mN"),
        x_axis_label="excitation F_m (mN)", y_axis_label="mm/s")))
    control = SplitContainer(direction="column", items=[
        plot("control", ("/control.target_g", "target (g)"), ("/control.measured_g",
                                                               "measured (g)"), y_label="g"),
        response,
        SplitItem(content=LogPanel(title="events", config=LogConfig(topic_to_render="/log"))),
    ])
    def raw(title: str, topic: str, proportion: float) -> SplitItem:
        return SplitItem(proportion=proportion, content=RawMessagesPanel(
            title=title, config=RawMessagesConfig(topic_path=topic, expansion="all")))

    def button(service: str, text: str, tip: str, color: str | None = None) -> SplitItem:
        return SplitItem(content=ServiceCallPanel(title=text, config=ServiceCallConfig(
            service_name=service, request_payload="{}", button_text=text, button_tooltip=tip,
            button_color=color, editing_mode=False, timeout_seconds=10)))

    def row(*items: SplitItem) -> SplitItem:
        return SplitItem(content=SplitContainer(direction="row", items=list(items)))

    operator = SplitContainer(direction="column", items=[
        raw("status", "/status", 3),
        raw("prompt", "/prompt", 2),
        row(button("confirm", "confirm", "answer the prompt waiting: go on"),
            button("decline", "decline", "answer the prompt waiting: stop the run")),
        row(button("hold", "hold", "hold the schedule (level and frequency) where it is"),
            button("resume", "resume", "go on with the schedule")),
        row(button("level_down", "level -1 dB", "lower the target by 1 dB"),
            button("level_up", "level +1 dB", "raise the target by 1 dB")),
        button("abort", "ABORT", "ramp the drive down to 0 V and end the run", "#d32f2f"),
    ])
    layout = Layout(content=SplitContainer(direction="row", items=[
        SplitItem(proportion=3, content=signals), SplitItem(proportion=2, content=control),
        SplitItem(proportion=1, content=operator)]))
    return layout.to_json()
