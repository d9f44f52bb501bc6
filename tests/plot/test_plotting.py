"""The paper's single-rotor figures: layout, labels, data equal to the trajectory, PNG output."""

import importlib.util
from pathlib import Path

import equinox as eqx
import jax
import jax.numpy as jnp
import matplotlib.image
import numpy as np
import pytest
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

import rotorjax as rj
from rotorjax import paper
from rotorjax._analysis.spectra import rms_spectrum
from rotorjax.paper import CASE_26, CASE_28, RIG_OMEGA
from rotorjax.plot._trajectory import eight_panel, lyapunov_plot, orbit_plot

S = 16
K = 30
RIG = paper.rig()


@pytest.fixture(scope="module")
def traj26():
    return rj.simulate(
        "coupled", rj.Params(**CASE_26), transient_cycles=50, record_cycles=K, samples_per_cycle=S
    )


@pytest.fixture(scope="module")
def traj28():
    return rj.simulate(
        "coupled", rj.Params(**CASE_28), transient_cycles=50, record_cycles=K, samples_per_cycle=S
    )


@pytest.fixture(scope="module")
def traj_sync():
    """A synchronous rotor (case (26) damped harder: settled in 50 cycles): its section is
    one point repeated to ~1e-13, the integrator's tolerance."""
    p = rj.Params(**{**CASE_26, "he": 0.2, "B0": 0.02, "B1": 0.1})
    return rj.simulate("coupled", p, transient_cycles=50, record_cycles=K, samples_per_cycle=S)


@pytest.fixture(scope="module")
def lyap26():
    return rj.lyapunov("coupled", rj.Params(**CASE_26), transient_cycles=20, record_cycles=40)


def _saves_png(fig, path: Path):
    fig.savefig(path, dpi=40)
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    image = matplotlib.image.imread(path)
    assert image.ndim == 3 and image.shape[0] > 50 and image.shape[1] > 50
    assert np.std(image[..., :3]) > 0  # not blank


def _lines(ax):
    return [(np.asarray(l.get_xdata()), np.asarray(l.get_ydata())) for l in ax.get_lines()]


def _closed(traj, c):
    """tau and states over the first c recorded cycles, closed by section point c."""
    samples, section = np.asarray(traj.samples), np.asarray(traj.section)
    tau = np.append(traj.sample_tau[:c].ravel(), 2 * np.pi * (traj.transient_cycles + c))
    y = np.vstack([samples[:c].reshape(-1, 4), section[c]])
    return tau, y


@pytest.mark.parametrize("case", ["traj26", "traj28"])
def test_eight_panel_layout_and_data(request, case, tmp_path):
    traj = request.getfixturevalue(case)
    c = 12
    fig = eight_panel(traj, cycles=c, title="test")
    assert isinstance(fig, Figure)
    axes = fig.axes
    assert len(axes) == 8
    assert all(not ax.child_axes for ax in axes)  # no dimensional axes without scales
    tau, y = _closed(traj, c)
    section = np.asarray(traj.section)
    orders, rms_u = rms_spectrum(np.asarray(traj.samples)[..., 0].reshape(-1), S)
    _, rms_v = rms_spectrum(np.asarray(traj.samples)[..., 2].reshape(-1), S)
    for j, (name, i, rms) in enumerate([("u", 0, rms_u), ("v", 2, rms_v)]):
        a, ph, sec, spec = axes[j], axes[2 + j], axes[4 + j], axes[6 + j]
        assert (a.get_xlabel(), a.get_ylabel()) == ("τ [rad]", name)
        ((x, yy),) = _lines(a)
        np.testing.assert_array_equal(x, tau)
        np.testing.assert_array_equal(yy, y[:, i])
        assert (ph.get_xlabel(), ph.get_ylabel()) == (name, f"{name}′")
        ((x, yy),) = _lines(ph)
        np.testing.assert_array_equal(x, y[:, i])
        np.testing.assert_array_equal(yy, y[:, i + 1])
        ((x, yy),) = _lines(sec)
        np.testing.assert_array_equal(x, section[:, i])
        np.testing.assert_array_equal(yy, section[:, i + 1])
        assert len(x) == K
        assert spec.get_ylabel() == f"RMS {name}" and "order" in spec.get_xlabel()
        ((x, yy),) = _lines(spec)
        shown = np.asarray(orders) <= 3.0
        np.testing.assert_allclose(x, np.asarray(orders)[shown])
        np.testing.assert_allclose(yy, np.asarray(rms)[shown], rtol=1e-12, atol=1e-15)
        assert spec.texts, "the strongest lines are labelled with their order"
    titles = [ax.get_title(loc="left") for ax in axes]
    assert [t[:3] for t in titles] == [f"({ch})" for ch in "abcdefgh"]
    assert fig.get_suptitle() == "test"
    _saves_png(fig, tmp_path / "eight.png")


def test_eight_panel_dimensional_axes(traj28, tmp_path):
    omega = RIG_OMEGA
    scales = RIG.scales(omega)
    fig = eight_panel(traj28, cycles=5, scales=scales)
    FigureCanvasAgg(fig).draw()
    axes = fig.axes
    assert len(axes) == 8
    assert all(len(ax.child_axes) == 2 for ax in axes)
    a = axes[0]
    top, right = a.child_axes
    assert top.get_xlabel() == "t [s]" and right.get_ylabel() == "x [m]"
    np.testing.assert_allclose(top.get_xlim(), np.asarray(a.get_xlim()) / omega)
    np.testing.assert_allclose(right.get_ylim(), np.asarray(a.get_ylim()) / scales.u_per_x)
    ph = axes[3]  # v v'
    top, right = ph.child_axes
    assert top.get_xlabel() == "y [m]" and "dot{y}" in right.get_ylabel()
    np.testing.assert_allclose(right.get_ylim(), np.asarray(ph.get_ylim()) / scales.uprime_per_xdot)
    spec = axes[6]
    top, right = spec.child_axes
    assert top.get_xlabel() == "f [Hz]"
    np.testing.assert_allclose(top.get_xlim(), np.asarray(spec.get_xlim()) * omega / (2 * np.pi))
    # The paper's section 7 factors: u/x = 40.4 1/m, u'/xdot = 0.351 s/m.
    assert scales.u_per_x == pytest.approx(40.4, rel=3e-3)
    assert scales.uprime_per_xdot == pytest.approx(0.351, rel=3e-3)
    _saves_png(fig, tmp_path / "eight_dim.png")


def test_eight_panel_cycles_clipped_to_the_record(traj26):
    fig = eight_panel(traj26, cycles=10 * K)
    ((x, _),) = _lines(fig.axes[0])
    assert len(x) == K * S  # all samples, no closing point past the record
    np.testing.assert_array_equal(x, traj26.sample_tau.ravel())


def test_orbit_plot_groups_and_numbers(traj26, tmp_path):
    fig = orbit_plot(traj26, cycles=12, per_panel=3)
    axes = fig.axes
    assert len(axes) == 5  # four groups of three cycles, then the section
    samples, section = np.asarray(traj26.samples), np.asarray(traj26.section)
    for n, ax in enumerate(axes[:4]):
        assert (ax.get_xlabel(), ax.get_ylabel()) == ("u", "v")
        (x, y), (px, py) = _lines(ax)
        first, last = 3 * n, 3 * n + 3
        orbit = np.vstack([samples[first:last].reshape(-1, 4), section[last]])
        np.testing.assert_array_equal(x, orbit[:, 0])
        np.testing.assert_array_equal(y, orbit[:, 2])
        np.testing.assert_array_equal(px, section[first : last + 1, 0])
        np.testing.assert_array_equal(py, section[first : last + 1, 2])
        assert [t.get_text() for t in ax.texts] == [str(k + 1) for k in range(first, last + 1)]
    ((x, y),) = _lines(axes[4])
    np.testing.assert_array_equal(x, section[:, 0])
    np.testing.assert_array_equal(y, section[:, 2])
    assert len(axes[4].texts) == K  # K = 30 <= number_limit: numbered
    _saves_png(fig, tmp_path / "orbit.png")


def test_orbit_plot_many_points_not_numbered(traj28, tmp_path):
    scales = RIG.scales(RIG_OMEGA)
    fig = orbit_plot(traj28, cycles=K, scales=scales, number_limit=10)
    axes = fig.axes
    assert len(axes) == 2
    assert not axes[0].texts and not axes[1].texts
    assert axes[1].child_axes[0].get_xlabel() == "x [m]"
    assert axes[1].child_axes[1].get_ylabel() == "y [m]"
    (x, _), _ = _lines(axes[0])
    assert len(x) == K * S
    _saves_png(fig, tmp_path / "orbit28.png")


def test_lyapunov_plot(lyap26, tmp_path):
    fig = lyapunov_plot(lyap26)
    (ax,) = fig.axes
    lines = ax.get_lines()
    running = np.asarray(lyap26.running)
    assert len(lines) == 1 + 4  # the zero line, then one per exponent
    for i, line in enumerate(lines[1:]):
        np.testing.assert_array_equal(line.get_xdata(), np.arange(1, running.shape[0] + 1))
        np.testing.assert_array_equal(line.get_ydata(), running[:, i])
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    exps = np.asarray(lyap26.exponents)
    se = np.asarray(lyap26.stderr)
    assert labels == [f"λ{i + 1} = {exps[i]:+.4f} ± {se[i]:.1e}" for i in range(4)]
    # each final value drawn with its standard error: a bar of +- stderr at the last cycle
    bars = [c for c in ax.collections if hasattr(c, "get_segments")]
    assert len(bars) == 4
    for i, bar in enumerate(bars):
        np.testing.assert_allclose(bar.get_segments()[0][:, 1], exps[i] + np.array([-1, 1]) * se[i])
    assert f"{float(lyap26.sum_residual):.1e}" in ax.get_title()
    assert "sum-rule residual" in ax.get_title()
    assert exps[0] > 0  # case (26) is chaotic even over this short horizon
    _saves_png(fig, tmp_path / "lyap.png")


def _span_and_offsets(fig, ax):
    """An axes' (x span, y span) and its offset texts, as drawn."""
    FigureCanvasAgg(fig).draw()
    spans = np.ptp(ax.get_xlim()), np.ptp(ax.get_ylim())
    return spans, (ax.xaxis.get_offset_text().get_text(), ax.yaxis.get_offset_text().get_text())


def test_a_synchronous_section_is_drawn_as_one_point_not_a_cloud(traj_sync):
    section = np.asarray(traj_sync.section)
    assert np.ptp(section, axis=0).max() < 1e-9  # the section: one point, to the tolerance
    scale = np.abs(np.asarray(traj_sync.samples)).max()  # ~0.27
    eight, orbit = eight_panel(traj_sync), orbit_plot(traj_sync)
    # (e), (f) and the orbit plot's section: a span of a twentieth of the motion, no offset
    # (matplotlib alone gives a span of ~1e-13 and an offset text '+1.1298e-1', a cloud)
    for fig, ax in ((eight, eight.axes[4]), (eight, eight.axes[5]), (orbit, orbit.axes[-1])):
        spans, offsets = _span_and_offsets(fig, ax)
        assert min(spans) > 0.04 * scale, (ax.get_title(loc="left"), spans)
        assert offsets == ("", ""), (ax.get_title(loc="left"), offsets)
    for ax in eight.axes[:4]:  # the curves: their own ranges, plain tick values
        spans, offsets = _span_and_offsets(eight, ax)
        assert offsets == ("", "") and spans[1] > 0.2
    # the 21 points of the orbit's panel and the 30 of the section on one spot: one label each
    assert [t.get_text() for t in orbit.axes[0].texts] == ["1, 2, 3, …"]
    assert [t.get_text() for t in orbit.axes[1].texts] == ["1, 2, 3, …"]


def test_keep_span_leaves_a_wide_range_alone_and_refuses_bad_arguments():
    from rotorjax.plot import keep_span, motion_scale

    fig = Figure()
    ax = fig.subplots()
    ax.plot([0.0, 1.0], [0.2, 0.2 + 1e-12])
    assert keep_span(ax, motion_scale([0.2])) == "y"  # y: widened; x: wide already
    assert np.ptp(ax.get_xlim()) == pytest.approx(1.1) and np.ptp(ax.get_ylim()) > 0.01
    assert motion_scale([np.nan, 0.0]) == 1e-6  # a rotor at rest: the floor
    with pytest.raises(ValueError, match="scale must be a positive number"):
        keep_span(ax, 0.0)
    with pytest.raises(ValueError, match="axes must be"):
        keep_span(ax, 1.0, axes="z")


def _stacked(tree):
    """A batch of two copies of a single-rotor result (no recompilation)."""
    return jax.tree.map(lambda a: np.stack([a, a]), tree)


def test_errors_trajectory(traj26):
    no_samples = eqx.tree_at(lambda t: t.samples, traj26, None)
    for fn in (eight_panel, orbit_plot):
        with pytest.raises(ValueError, match="samples"):
            fn(no_samples)
        with pytest.raises(ValueError, match="cycles"):
            fn(traj26, cycles=0)
        with pytest.raises(ValueError, match="batch"):
            fn(_stacked(traj26))
    one = jax.tree.map(lambda a: a[1], _stacked(traj26))  # the documented way to pick a rotor
    assert len(orbit_plot(one).axes) == 2
    with pytest.raises(ValueError, match="per_panel"):
        orbit_plot(traj26, per_panel=0)
    # another model's state (here 2 components): a clear refusal, not an IndexError
    oscillator = lambda t, y, q: jnp.stack([y[1], -0.1 * y[1] - y[0] + jnp.cos(t)])  # noqa: E731
    two = rj.simulate(
        oscillator, rj.Params(**CASE_26), np.array([0.1, 0.0]), record_cycles=4,
        samples_per_cycle=8,
    )  # fmt: skip
    for fn in (eight_panel, orbit_plot):
        with pytest.raises(ValueError, match="a state of 2 components"):
            fn(two)
    with pytest.raises(ValueError, match="u_per_x"):
        eight_panel(traj26, scales=rj.Scales(u_per_x=-1.0, uprime_per_xdot=1.0, tau_per_t=1.0))


def test_errors_lyapunov(lyap26):
    with pytest.raises(ValueError, match="keep_running"):
        lyapunov_plot(eqx.tree_at(lambda r: r.running, lyap26, None))
    with pytest.raises(ValueError, match="batch"):
        lyapunov_plot(_stacked(lyap26))


@pytest.mark.slow
def test_make_gallery_quick(tmp_path):
    path = Path(__file__).resolve().parents[2] / "scripts" / "make_gallery.py"
    spec = importlib.util.spec_from_file_location("make_gallery", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    assert module.main(["--out", str(tmp_path), "--quick", "--samples-per-cycle", "16"]) == 0
    names = sorted(p.name for p in tmp_path.glob("*.png"))
    assert names == [
        "case26_eight_panel.png",
        "case26_lyapunov.png",
        "case26_orbit.png",
        "case28_eight_panel.png",
        "case28_orbit.png",
    ]
    for name in names:
        assert (tmp_path / name).stat().st_size < 600_000


def test_failed_lane_still_plots_with_its_status(traj26, tmp_path):
    samples = np.array(traj26.samples)
    samples[K // 2 :] = np.nan
    section = np.array(traj26.section)
    section[K // 2 :] = np.nan
    failed = eqx.tree_at(
        lambda t: (t.samples, t.section, t.status),
        traj26,
        (samples, section, np.asarray(rj.Status.unbounded)),
    )
    for fn in (eight_panel, orbit_plot):
        fig = fn(failed, title="t")
        assert fig.get_suptitle() == "t [status: unbounded]"
        _saves_png(fig, tmp_path / f"{fn.__name__}.png")
