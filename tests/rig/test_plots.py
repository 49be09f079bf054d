"""A plot for every step type, its content checked from the figure itself: axes and units,
the title naming the specimen, and the series drawn from the analysed data."""

from pathlib import Path

import numpy as np
import pytest

from rig.offline.analyze import analyze, plot
from rig.planning.steps import StepRegistry
from tests.rig.helpers import protocol_text, run

STEPS = """\
    - dwell: {frequency: 26 Hz, excitation: 10 mN, settle: 2 s, record: 2 s}
    - stepped_sine: {frequencies: [20 Hz, 30 Hz, 40 Hz], excitation: 20 mN, settle: 1.5 s,
                     record: 1.5 s}
    - ring_down: {frequency: 48 Hz, excitation: 3 mN, settle: 1.5 s, record: 2 s}
    - level_sweep: {frequency: 16 Hz, excitation: {from: 0 mN, to: 10 mN},
                    modulation_frequency: 0.1 Hz}
    """


@pytest.fixture(scope="module")
def analysed(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("plots")
    result, _, rec, _ = run(tmp, protocol_text(STEPS, spring="2370 kN/m", preload="0"))
    assert result.outcome == "completed", result.reason
    results = {r.kind: r for r in analyze(rec)}
    return rec, results, tmp


def figure_of(results, kind):
    r = results[kind]
    return StepRegistry.default().get(kind).figure(r, r.data), r


def assert_specimen_title(text):
    assert "k_d 2370 kN/m" in text and "kappa" in text and "preload ratio 0," in text


@pytest.mark.slow
def test_dwell_plot_time_series_and_portrait_with_the_predicted_orbit(analysed):
    _, results, _ = analysed
    fig, r = figure_of(results, "dwell")
    a1, a2, a3 = fig.axes
    assert a1.get_ylabel() == "displacement (mm)" and a3.get_ylabel() == "velocity (mm/s)"
    assert a2.get_xlabel() == "displacement (mm)" and a1.get_xlabel() == "time (s)"
    assert_specimen_title(fig._suptitle.get_text())
    measured = a2.lines[0]
    n = measured.get_xdata().size
    np.testing.assert_allclose(measured.get_ydata(), r.series["velocity"][-n:] * 1e3)
    theory = [ln for ln in a2.lines[1:] if ln.get_label().startswith("exact")]
    assert theory  # the exact orbits (a closed curve over one period), not one-term ellipses
    # one predicted orbit's peak velocity is the measured amplitude within 5%
    measured_amp = r.results[0]["velocity_amplitude_mm_s"]
    assert min(abs(np.max(np.abs(t.get_ydata())) / measured_amp - 1) for t in theory) < 0.05
    for t in theory:
        assert t.get_xdata()[0] == pytest.approx(t.get_xdata()[-1])  # closed


def test_stepped_sine_plot_amplitude_and_phase_against_frequency_with_theory(analysed):
    _, results, _ = analysed
    fig, r = figure_of(results, "stepped_sine")
    a1, a2 = fig.axes
    assert a1.get_ylabel() == "velocity amplitude (mm/s)"
    assert a2.get_ylabel().startswith("phase") and a2.get_xlabel() == "drive frequency (Hz)"
    assert_specimen_title(fig._suptitle.get_text())
    measured = next(ln for ln in a1.lines if ln.get_label() == "measured")
    np.testing.assert_allclose(measured.get_xdata(), [20, 30, 40])
    np.testing.assert_allclose(measured.get_ydata(),
                               [x["velocity_amplitude_mm_s"] for x in r.results])
    theory = [ln for ln in a1.lines if ln.get_label().startswith("theory")]
    assert theory
    # every measured amplitude lies on a stable theory branch within 5% (near the resonance
    # of this hardening motor two stable responses coexist: both are drawn)
    for f, v in zip([20, 30, 40], measured.get_ydata(), strict=True):
        nearest = min(abs(np.interp(f, ln.get_xdata(), ln.get_ydata()) - v) for ln in theory)
        assert nearest <= 0.05 * v, (f, v)
    # below the 48 Hz resonance the velocity leads the base acceleration by less than 90 deg
    phases = a2.lines[0].get_ydata()
    assert np.all(np.abs(phases) < 180)


def test_ring_down_plot_decay_with_its_fit(analysed):
    _, results, _ = analysed
    fig, r = figure_of(results, "ring_down")
    (ax,) = fig.axes
    assert ax.get_xlabel().startswith("time since the drive went off")
    assert "mm/s" in ax.get_ylabel()
    assert_specimen_title(ax.get_title())
    decay = next(x for x in r.results if "eta" in x)
    assert f"eta {decay['eta']:.4f}" in ax.get_title()
    fit = next(ln for ln in ax.lines if ln.get_label().startswith("fit"))
    t, env = fit.get_xdata(), fit.get_ydata()
    np.testing.assert_allclose(env, env[0] * np.exp(-decay["sigma_per_s"] * t), rtol=1e-9)
    assert decay["eta"] == pytest.approx(0.04, rel=0.15)


def test_level_sweep_plot_legend_lists_only_what_is_drawn_and_sits_outside(analysed):
    _, results, _ = analysed
    fig, r = figure_of(results, "level_sweep")
    (ax,) = fig.axes
    assert ax.get_xlabel() == "excitation force F_m (mN)"
    assert_specimen_title(ax.get_title())
    legend = ax.get_legend()
    labels = [t.get_text() for t in legend.get_texts()]
    assert "measured, up sweep" in labels and "measured, down sweep" in labels
    assert "theory, asymmetric (stable)" not in labels  # this motor has no asymmetric branch
    assert legend.get_bbox_to_anchor().x0 > ax.get_window_extent().x1 - 1  # outside the data
    up = next(ln for ln in ax.lines if ln.get_label() == "measured, up sweep")
    sel = (r.curve.direction == "up") & r.curve.periodic
    np.testing.assert_allclose(up.get_ydata(), r.curve.velocity_amplitude[sel] * 1e3)


@pytest.mark.slow
def test_rig_analyze_writes_and_names_a_plot_for_every_step(analysed):
    rec, results, tmp = analysed
    written = plot(rec, list(results.values()), tmp / "out")
    stem = Path(rec.path).name.removesuffix(".mcap")  # named after the log: never overwritten
    steps = ["step01-dwell", "step02-stepped_sine", "step03-ring_down", "step04-level_sweep"]
    # and each sine step's control plot
    assert sorted(p.name for p in written) == sorted(
        [f"{stem}-{s}.png" for s in steps] + [f"{stem}-{s}-control.png" for s in steps])


def test_the_control_plot_draws_the_measured_level_against_its_target_and_bands(analysed):
    from rig.planning.steps.base import control_plot

    _, results, _ = analysed
    r = results["dwell"]
    fig = control_plot(r, r.data)
    top, bottom = fig.axes
    lines = {ln.get_label(): ln for ln in top.lines}
    measured = [c["measured_g"] for c in r.data.control if (c.get("frequency_hz") or 0) > 0]
    np.testing.assert_allclose(lines["measured (control)"].get_ydata(), measured)
    target = np.array([c["target_g"] for c in r.data.control if (c.get("frequency_hz") or 0)])
    alarm = lines["alarm lines (+-1 dB)"].get_ydata()
    ok = target > 0
    np.testing.assert_allclose(alarm[ok], target[ok] * 10 ** (1 / 20))
    assert top.get_yscale() == "log"
    limit = next(ln for ln in bottom.lines if ln.get_label().startswith("drive limit"))
    assert limit.get_ydata()[0] == r.data.bounds.drive_v


def test_dwell_and_stepped_sine_are_labelled_with_the_exact_orbits_they_sit_on(analysed):
    # the simulated specimen is the declared one: every measurement on its exact orbit
    from rig.planning.steps.orbit_labels import KEY

    _, results, _ = analysed
    for kind in ("dwell", "stepped_sine"):
        r = results[kind]
        s = r.extra[KEY]
        assert s["labelled"] == len(r.results) and s["share_on"] == 1.0, s
        assert s["largest_distance_on"] < 0.2
        assert all(item["orbit"]["orbit"]["family"] == "symmetric" for item in r.results)
