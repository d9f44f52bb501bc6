import jax
import jax.numpy as jnp
import numpy as np
import pytest

import rotorjax as rj


def whirl_radius(r, he, B1):
    """Radii of the synchronous circular whirl: a^2 [(1/r^2 + a^2 - 1)^2 + he^2] = B1^2."""
    k = 1 / r**2 - 1
    roots = np.roots([1, 2 * k, k**2 + he**2, -(B1**2)])  # cubic in s = a^2
    s = np.sort(roots[(abs(roots.imag) < 1e-12) & (roots.real > 0)].real)
    return np.sqrt(s)


def whirl_state(a, r, he, B1):
    phi = np.arctan2(he * a, a * (1 / r**2 + a**2 - 1))
    return np.array([a * np.cos(phi), a * np.sin(phi), -a * np.sin(phi), a * np.cos(phi)])


@pytest.mark.parametrize(
    "r,he,hi,B1", [(0.8, 0.05, 0.0, 0.1), (2.0, 0.1, 0.05, 0.05), (1.2, 0.03, 0.02, 0.3)]
)
def test_circular_whirl_is_an_exact_solution(r, he, hi, B1):
    (a,) = whirl_radius(r, he, B1)[-1:]
    y0 = whirl_state(a, r, he, B1)
    p = rj.Params(r, he, hi, 0.0, B1)
    traj = rj.simulate(
        "coupled",
        p,
        y0,
        record_cycles=10,
        samples_per_cycle=8,
        integrator=rj.Integrator(rtol=1e-11, atol=1e-13),
    )
    tau = traj.sample_tau
    expected = whirl_state(a, r, he, B1)
    phi = np.arctan2(expected[1], expected[0])
    u = a * np.cos(tau - phi)
    v = a * np.sin(tau - phi)
    s = np.asarray(traj.samples)
    np.testing.assert_allclose(s[..., 0], u, atol=1e-8)
    np.testing.assert_allclose(s[..., 2], v, atol=1e-8)
    # internal damping drops out: the radius does not depend on hi
    assert np.allclose(np.hypot(s[..., 0], s[..., 2]), a, atol=1e-8)


def test_batch_equals_loop_and_keeps_grid_shape():
    B1 = np.array([0.05, 0.12, 0.179])
    y0 = np.array([[0.0, 0.0, 0.0, 0.0], [0.3, 0.0, -0.3, 0.0]])
    p = rj.Params(3.5, 0.05, 0.0, 0.045, B1[None, :])
    batch = rj.simulate("coupled", p, y0[:, None, :], transient_cycles=3, record_cycles=4)
    assert batch.section.shape == (2, 3, 4, 4)
    assert batch.status.shape == (2, 3)
    for i in range(2):
        for j in range(3):
            one = rj.simulate(
                "coupled",
                rj.Params(3.5, 0.05, 0.0, 0.045, B1[j]),
                y0[i],
                transient_cycles=3,
                record_cycles=4,
            )
            np.testing.assert_allclose(batch.section[i, j], one.section, rtol=0, atol=1e-12)
            assert int(batch.num_steps[i, j]) == int(one.num_steps)


def _blowup(t, y, p):
    """The coupled model plus an anti-restoring cubic that blows up when mu > 1."""
    return rj.coupled(t, y, p) + jnp.array([0.0, 4 * (p.mu - 1) * y[0] ** 3, 0.0, 0.0])


def test_failing_lanes_are_flagged_and_do_not_poison_the_batch():
    mu = np.array([1.0, 3.0, 1.0, 1.0])
    y0 = np.array([[0.1, 0, 0, 0], [0.5, 0, 0, 0], [np.nan, 0, 0, 0], [0.2, 0, 0.1, 0]])
    p = rj.Params(1.5, 0.05, 0.0, 0.01, 0.1, mu=mu)
    traj = rj.simulate(_blowup, p, y0, record_cycles=5, integrator=rj.Integrator(bound=50.0))
    status = np.asarray(traj.status)
    assert status[0] == rj.Status.ok and status[3] == rj.Status.ok
    assert status[1] in (rj.Status.unbounded, rj.Status.max_steps)
    assert status[2] == rj.Status.nonfinite
    assert np.all(np.isnan(np.asarray(traj.final_state)[1:3]))
    for i in (0, 3):
        one = rj.simulate(
            _blowup,
            rj.Params(1.5, 0.05, 0.0, 0.01, 0.1, mu=1.0),
            y0[i],
            record_cycles=5,
            integrator=rj.Integrator(bound=50.0),
        )
        np.testing.assert_allclose(traj.section[i], one.section, atol=1e-12)


def test_step_budget_is_flagged():
    p = rj.Params(3.5, 0.05, 0.0, 0.045, 0.179)
    traj = rj.simulate(
        "coupled", p, record_cycles=3, integrator=rj.Integrator(max_steps_per_cycle=10)
    )
    assert int(traj.status) == rj.Status.max_steps
    assert np.isnan(np.asarray(traj.section)[-1]).all()


def test_chunks_give_the_same_result():
    p = rj.Params(3.5, 0.05, 0.0, np.linspace(0.02, 0.08, 7), 0.179)
    a = rj.simulate("coupled", p, record_cycles=3)
    b = rj.simulate("coupled", p, record_cycles=3, integrator=rj.Integrator(chunk_size=3))
    np.testing.assert_array_equal(np.asarray(a.section), np.asarray(b.section))


def test_backends_agree_on_a_periodic_orbit():
    p = rj.Params(3.5, 0.0, 0.05, 0.045, 0.179)
    a = rj.simulate("coupled", p, transient_cycles=50, record_cycles=5)
    b = rj.simulate(
        "coupled",
        p,
        transient_cycles=50,
        record_cycles=5,
        integrator=rj.Integrator(backend="diffeqsolve"),
    )
    np.testing.assert_allclose(a.section, b.section, atol=1e-6)


def test_input_errors():
    p = rj.Params(3.5, 0.05, 0.0, 0.045, 0.179)
    with pytest.raises(ValueError, match="last axis of length 4"):
        rj.simulate("coupled", p, np.zeros(3))
    with pytest.raises(ValueError, match="record_cycles"):
        rj.simulate("coupled", p, record_cycles=0)
    with pytest.raises(ValueError, match="do not broadcast"):
        rj.simulate("coupled", rj.Params(r=np.ones(3)), np.zeros((2, 4)))
    with pytest.raises(ValueError, match="unknown solver"):
        rj.Integrator(solver="rk4")
    with pytest.raises(ValueError, match="rtol"):
        rj.Integrator(rtol=-1.0)
    with pytest.raises(ValueError, match="compaction"):
        rj.Integrator(compaction=-1)
    with pytest.raises(ValueError, match="compaction"):
        rj.Integrator(compaction=1.5)
    with pytest.raises(ValueError, match="must return a state"):
        rj.simulate(lambda t, y, q: y[:2], p)
    # a model of another state size, run without y0: the message says what to pass
    with pytest.raises(ValueError, match="a model of 2 states needs y0 of 2 components"):
        rj.simulate(lambda t, y, q: jnp.stack([y[1], -y[0]]), p)


def test_refuses_float32():
    jax.config.update("jax_enable_x64", False)
    try:
        with pytest.raises(RuntimeError, match="float64"):
            rj.simulate("coupled", rj.Params(3.5), record_cycles=1)
    finally:
        jax.config.update("jax_enable_x64", True)


def test_run_cycles_is_the_batched_core_on_one_lane():
    """The one-lane API (used by orbits and the run-up) and the batched core agree (to
    rounding: one lane runs scalar code, a batch vectorised code)."""
    from rotorjax._engine import Recording, init_lane, run_cycles

    p = rj.Params(3.5, 0.05, 0.0, 0.045, 0.179)
    cfg = rj.Integrator()
    lane = init_lane(rj.coupled, p, 0.0, jnp.zeros(4), cfg)
    rec = Recording(count_steps=True)
    out = jax.jit(lambda ln: run_cycles(rj.coupled, p, ln, 0, 6, cfg, recording=rec))(lane)
    lane, samples, steps = out.lane, out.samples, out.steps
    traj = rj.simulate("coupled", p, record_cycles=6)
    np.testing.assert_allclose(np.asarray(samples[:, 0, :]), traj.section, rtol=0, atol=1e-12)
    np.testing.assert_array_equal(np.asarray(steps), np.asarray(traj.cycle_steps))
    assert int(lane.n_acc) == int(traj.num_steps)


def test_run_lanes_names_what_it_records_on_both_backends():
    """A :class:`Recording` says what to keep; :class:`LaneOutputs` names what came back."""
    from rotorjax._engine import Recording, init_lanes, run_lanes

    p = rj.Params(3.5, 0.05, 0.0, np.array([0.03, 0.045]), 0.179).broadcast((2,))
    rec = Recording(samples_per_cycle=2, record_from=1, count_steps=True)
    bare_rec = Recording(samples_per_cycle=2, record_from=1, save=False)
    outs = {}
    for backend in ("fused", "diffeqsolve"):
        cfg = rj.Integrator(backend=backend)
        lane = init_lanes(rj.coupled, p, jnp.zeros((2, 4)), cfg)
        outs[backend] = out = jax.jit(
            lambda ln, cfg=cfg: run_lanes(rj.coupled, p, ln, 0, 3, cfg, recording=rec)
        )(lane)
        assert out.samples.shape == (2, 2, 2, 4) and out.steps.shape == (2, 2)
        assert out.observed is None and out.obs_state is None
        assert (out.executed is None) == (backend == "diffeqsolve")
        bare = jax.jit(
            lambda ln, cfg=cfg: run_lanes(rj.coupled, p, ln, 0, 3, cfg, recording=bare_rec)
        )(lane)
        assert bare.samples is None and bare.steps is None and bare.executed is None
        np.testing.assert_array_equal(bare.lane.y, out.lane.y)  # the same landing points
    np.testing.assert_allclose(outs["fused"].samples, outs["diffeqsolve"].samples, atol=1e-6)


def test_samples_continue_through_the_cycles():
    """samples[k, 0] is the section point; the last sample of a cycle leads into the next."""
    p = rj.Params(3.5, 0.05, 0.0, 0.045, 0.179)
    traj = rj.simulate("coupled", p, transient_cycles=2, record_cycles=3, samples_per_cycle=4)
    s = np.asarray(traj.samples)
    np.testing.assert_array_equal(s[:, 0, :], np.asarray(traj.section))
    assert np.all(np.isfinite(s))
    # the samples inside the cycles come from the dense output: the steps are the same
    plain = rj.simulate("coupled", p, transient_cycles=2, record_cycles=3)
    np.testing.assert_array_equal(traj.section, plain.section)
    np.testing.assert_array_equal(traj.num_steps, plain.num_steps)


@pytest.mark.parametrize("backend", ["fused", "diffeqsolve"])
def test_what_is_recorded_does_not_change_what_is_computed(backend):
    """Case (26) is chaotic (lambda1 ~ 0.03/tau): a difference in the last bit of one step
    grows to O(1) within 300 cycles, so sections equal over 300 cycles (at 1, 32 and no
    samples per cycle) mean the same steps, whatever is recorded. (The reference backend
    over 30 cycles: it is slow.)"""
    p = rj.Params(**rj.paper.CASE_26)
    cfg = rj.Integrator(backend=backend)
    n = 300 if backend == "fused" else 30
    runs = {
        s: rj.simulate("coupled", p, record_cycles=n, samples_per_cycle=s, integrator=cfg)
        for s in (0, 1, 32)
    }
    for s in (0, 32):
        np.testing.assert_allclose(runs[s].section, runs[1].section, rtol=0, atol=1e-12)
        np.testing.assert_array_equal(runs[s].num_steps, runs[1].num_steps)
    assert np.abs(runs[1].section[-1] - runs[1].section[0]).max() > 0.01  # it moved


def test_samples_inside_a_cycle_are_the_solution_there():
    """The dense-output samples agree with scipy's DOP853 (rtol 1e-12) started from the
    section point, to the integration tolerance, at every sample of a cycle."""
    from scipy.integrate import solve_ivp

    p = rj.Params(3.5, 0.05, 0.0, 0.045, 0.179)
    cfg = rj.Integrator(rtol=1e-9, atol=1e-11)
    traj = rj.simulate(
        "coupled", p, transient_cycles=3, record_cycles=2, samples_per_cycle=16, integrator=cfg
    )
    field = jax.jit(lambda t, y: rj.coupled(t, y, p))
    tau = np.asarray(traj.sample_tau).reshape(2, 16)
    for k in range(2):
        ref = solve_ivp(
            lambda t, y: np.asarray(field(t, y)), (tau[k, 0], tau[k, -1]),
            np.asarray(traj.samples[k, 0]), method="DOP853", rtol=1e-12, atol=1e-14,
            t_eval=tau[k],
        )  # fmt: skip
        np.testing.assert_allclose(traj.samples[k], ref.y.T, atol=2e-7)


def test_efficiency_counts_the_lanes_waiting_at_the_end():
    p = rj.Params(
        3.5, 0.05, 0.0, np.array([0.02, 0.045, 0.06, 0.08])[:, None], np.array([0.05, 0.179])
    )
    traj = rj.simulate("coupled", p, record_cycles=4, integrator=rj.Integrator(devices=1))
    executed = np.asarray(traj.lane_steps)
    useful = np.asarray(traj.num_steps + traj.num_rejected)
    # every lane of a device share runs until the slowest lane of that share is done
    assert np.all(executed >= useful)
    assert executed.max() == useful.max()
    assert traj.efficiency == pytest.approx(useful.sum() / executed.sum())
    assert 0 < traj.efficiency <= 1
    ref = rj.simulate(
        "coupled", p, record_cycles=4, integrator=rj.Integrator(backend="diffeqsolve")
    )
    assert np.isnan(ref.efficiency)


def test_stage_sizes_halve_down_to_the_narrowest_stage():
    from rotorjax._engine.chunks import LANE_ALIGN
    from rotorjax._engine.loop import MIN_STAGE, stage_sizes

    assert stage_sizes(1, 3) == [1]
    assert stage_sizes(MIN_STAGE, 3) == [MIN_STAGE]
    assert stage_sizes(48, 3) == [48, 24, 16]
    assert stage_sizes(4096, 3) == [4096, 2048, 1024, 512]
    assert stage_sizes(4096, 0) == [4096]
    for lanes in (24, 40, 96, 1000):
        sizes = stage_sizes(lanes, 5)
        assert all(a > b for a, b in zip(sizes, sizes[1:], strict=False))
        assert all(s % LANE_ALIGN == 0 and s >= MIN_STAGE for s in sizes[1:])


def test_compaction_saves_lane_steps_and_changes_nothing_else():
    """Gathering the running lanes into narrower batches is invisible in the results."""
    B0, B1 = np.meshgrid([0.02, 0.045, 0.06, 0.08], np.linspace(0.03, 0.24, 12), indexing="ij")
    p = rj.Params(3.5, 0.05, 0.0, B0, B1)  # 48 rotors: periodic, subharmonic, chaotic
    runs = {
        c: rj.simulate(
            "coupled",
            p,
            transient_cycles=3,
            record_cycles=6,
            samples_per_cycle=2,
            integrator=rj.Integrator(devices=1, compaction=c),
        )  # fmt: skip
        for c in (0, 1, 3)
    }
    steps = np.asarray(runs[0].num_steps + runs[0].num_rejected)
    assert steps.max() > 1.5 * steps.min()  # the rotors do differ in cost
    for c in (1, 3):
        for name in ("samples", "final_state", "status", "num_steps", "num_rejected"):
            np.testing.assert_array_equal(getattr(runs[c], name), getattr(runs[0], name))
        np.testing.assert_array_equal(runs[c].cycle_steps, runs[0].cycle_steps)
    executed = {c: float(np.sum(runs[c].lane_steps)) for c in runs}
    assert executed[0] > executed[1] > executed[3] >= float(steps.sum())
    assert runs[0].efficiency < runs[1].efficiency < runs[3].efficiency <= 1.0
    # the costliest rotor runs in every stage: its lane-steps are its own steps
    assert float(np.max(runs[3].lane_steps)) == float(steps.max())


def test_compaction_carries_the_observer_state_along():
    B1 = np.linspace(0.05, 0.24, 24)
    p = rj.Params(3.5, 0.05, 0.0, 0.045, B1)
    a, b = (
        rj.lyapunov(
            "coupled",
            p,
            transient_cycles=2,
            record_cycles=8,
            integrator=rj.Integrator(devices=1, compaction=c),
        )  # fmt: skip
        for c in (0, 2)
    )
    np.testing.assert_array_equal(a.exponents, b.exponents)
    np.testing.assert_array_equal(a.running, b.running)
    np.testing.assert_array_equal(a.trajectory.section, b.trajectory.section)
    assert float(np.sum(b.trajectory.lane_steps)) < float(np.sum(a.trajectory.lane_steps))


def test_automatic_compaction_only_for_long_runs():
    """``compaction=None`` compacts when lanes x cycles reach the device's threshold."""
    from rotorjax._engine import chunks, loop

    p = rj.Params(3.5, 0.05, 0.0, 0.045, np.linspace(0.03, 0.24, 24))
    cfg = rj.Integrator(devices=1)
    short = rj.simulate("coupled", p, record_cycles=4, integrator=cfg)
    assert np.all(np.asarray(short.lane_steps) == float(np.max(short.lane_steps)))  # one stage
    plan = loop.device_lane_plan()
    try:
        loop.device_lane_plan = lambda: plan._replace(compact_from=24 * 4)
        jax.clear_caches()  # the threshold is read when the loop is traced
        long = rj.simulate("coupled", p, record_cycles=4, integrator=cfg)
    finally:
        loop.device_lane_plan = chunks.device_lane_plan
        jax.clear_caches()
    np.testing.assert_array_equal(long.section, short.section)
    assert float(np.sum(long.lane_steps)) < float(np.sum(short.lane_steps))


def test_compaction_keeps_failed_lanes_flagged_and_the_rest_unchanged():
    """Lanes that fail mid-run drop out of the running set like finished ones.

    A built-in model: its programs give the same bits at every stage width (see
    ``test_builtin_models_give_the_same_bits_at_every_width``); a user field's need not, so
    the rotors that fail are forced beyond the bound rather than given a field of their own.
    """
    n = 24
    B1 = np.linspace(0.05, 0.2, n)
    B1[1::6] = 8.0  # every sixth lane is forced beyond the bound within its first cycle
    y0 = np.tile([0.1, 0.0, 0.0, 0.0], (n, 1)) * (1 + np.arange(n))[:, None] / n
    y0[5] = np.nan
    p = rj.Params(1.5, 0.05, 0.0, 0.01, B1)
    runs = [
        rj.simulate(
            "coupled",
            p,
            y0,
            record_cycles=5,
            integrator=rj.Integrator(bound=1.5, devices=1, compaction=c),
        )  # fmt: skip
        for c in (0, 2)
    ]
    status = np.asarray(runs[1].status)
    assert status[5] == rj.Status.nonfinite
    assert np.all(status[1::6] == rj.Status.unbounded)
    assert np.all(np.asarray(runs[1].num_steps)[1::6] > 0)  # mid-run, not at the start
    assert np.sum(status == rj.Status.ok) == n - 5
    for name in ("section", "final_state", "status", "num_steps", "num_rejected"):
        np.testing.assert_array_equal(getattr(runs[1], name), getattr(runs[0], name))
    assert float(np.sum(runs[1].lane_steps)) < float(np.sum(runs[0].lane_steps))  # it compacted
