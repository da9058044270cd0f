"""Debris sources and their transport (pcm_phm.scenarios.debris_sources): analytic checks of
every law, conservation of the debris between the two filters, and the indicators it feeds."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from pcm_phm.errors import InputError
from pcm_phm.physics.fluid import get_fluid
from pcm_phm.scenarios.debris_sources import (
    SOURCES,
    capture_fraction,
    default_debris_sources,
    draw_unit_debris,
    effective_diameter,
    film_factor,
    hp_capture_probability,
    load_debris_sources,
    mean_abs_with_oscillation,
    nrev_slip_speed_m_s,
    pump_wear_rate,
    size_nodes,
    source_transport,
)

SRC = default_debris_sources()


def test_capture_by_size_meets_its_rating_and_rises_with_size() -> None:
    d = np.geomspace(1e-6, 40e-6, 50)
    e = capture_fraction(d, SRC.hp_rated_diameter_m, SRC.hp_rated_beta, SRC.beta_slope)
    assert float(capture_fraction(5e-6, 5e-6, 200.0, 4.0)) == pytest.approx(1 - 1 / 200.0)
    assert (np.diff(e) > 0).all() and (e > 0).all() and (e < 1).all()


def test_every_particle_ends_in_one_of_the_two_filters() -> None:
    """The loop's closed form against its series of passes, and against a Monte-Carlo of
    particles going round the circuit (seeded)."""
    d = np.array([2e-6, 5e-6, 12e-6])
    before, after = hp_capture_probability(d, SRC)
    e_h = capture_fraction(d, SRC.hp_rated_diameter_m, SRC.hp_rated_beta, SRC.beta_slope)
    e_l = capture_fraction(d, SRC.lp_rated_diameter_m, SRC.lp_rated_beta, SRC.beta_slope)
    series = sum(((1 - e_h) * (1 - e_l)) ** n * e_h for n in range(2000))
    np.testing.assert_allclose(before, series, rtol=1e-12)
    np.testing.assert_allclose(after, (1 - e_l) * before, rtol=1e-12)
    rng = np.random.default_rng(5)
    for j in range(len(d)):
        ends_hp = 0
        n = 20_000
        for _ in range(n):  # enters on the return side: the LP filter first
            while True:
                if rng.random() < e_l[j]:
                    break
                if rng.random() < e_h[j]:
                    ends_hp += 1
                    break
        assert ends_hp / n == pytest.approx(
            after[j], abs=4 * math.sqrt(after[j] * (1 - after[j]) / n) + 1e-3
        )


def test_size_quadrature_holds_the_lognormal_moments() -> None:
    med, gsd = 6e-6, 1.9
    d, w = size_nodes(med, gsd)
    assert w.sum() == pytest.approx(1.0)
    for k in (-1, 1, 2, 3):
        exact = med**k * math.exp(0.5 * (k * math.log(gsd)) ** 2)
        assert float(np.sum(w * d**k)) == pytest.approx(exact, rel=1e-9)


def test_transport_shares_follow_where_each_source_enters() -> None:
    share, d32 = source_transport(SRC)
    pump, act, ing = (share[SOURCES.index(s)] for s in SOURCES)
    # the servicing fluid enters before the HP filter, the pump half so, the actuators behind
    # the LP filter: their coarse debris mostly ends there
    assert 0 < act < pump < ing < 1
    for j, s in enumerate(SOURCES):
        d, _ = size_nodes(SRC.median_m(s), SRC.gsd(s))
        assert d.min() < d32[j] < d.max()


def test_effective_diameter_is_the_sauter_mean_of_the_mix() -> None:
    v = np.array([[1.0, 1.0, 0.0], [0.0, 0.0, 0.0], [2.0, 0.0, 0.0]])
    d32 = np.array([2e-6, 6e-6, 9e-6])
    out = effective_diameter(v, d32, 1e-6)
    assert out[0] == pytest.approx(2.0 / (1 / 2e-6 + 1 / 6e-6))
    assert out[1] == 1e-6 and out[2] == pytest.approx(2e-6)


def test_phase_mean_of_a_speed_with_an_oscillation() -> None:
    phi = np.linspace(0, 2 * np.pi, 200_001)[:-1]
    for v, amp in ((0.0, 1.0), (0.3, 1.0), (-0.9, 1.0), (2.0, 1.0), (0.5, 0.0)):
        numeric = float(np.mean(np.abs(v + amp * np.cos(phi))))
        assert float(mean_abs_with_oscillation(np.array([v]), amp)[0]) == pytest.approx(
            numeric, rel=1e-6, abs=1e-9
        )
    assert nrev_slip_speed_m_s("manoeuvre", SRC) > nrev_slip_speed_m_s("ground", SRC) > 0


def test_pump_wear_of_its_three_pairs() -> None:
    """At zero stroke only the balanced faces wear; the bore term adds tan^2; all linear in p."""
    area, n, r, w = 3.6e-5, 9, 0.02, 523.6
    p = 2.0e7
    faces = (
        SRC.asperity_share_faces * 0.5 * n * p * area * w * r
        * (SRC.slipper_residual + SRC.valve_plate_residual * SRC.valve_plate_radius_ratio)
    ) / SRC.hardness_pump_pa  # fmt: skip
    assert pump_wear_rate(np.full(5, p), np.zeros(5), n, area, r, w, SRC) == pytest.approx(faces)
    th = 0.2
    bore = (
        SRC.asperity_share_bore * SRC.bore_land_factor * 0.5 * n * p * area
        * math.tan(th) ** 2 * (2 / math.pi) * w * r / SRC.hardness_pump_pa
    )  # fmt: skip
    slip_cos = SRC.asperity_share_faces * SRC.slipper_residual * 0.5 * n * p * area * w * r
    expect = faces + bore + slip_cos * (1 / math.cos(th) - 1) / SRC.hardness_pump_pa
    got = pump_wear_rate(np.full(3, p), np.full(3, th), n, area, r, w, SRC)
    assert got == pytest.approx(expect, rel=1e-12)
    assert pump_wear_rate(np.full(3, 2 * p), np.full(3, th), n, area, r, w, SRC) == pytest.approx(
        2 * got
    )


def test_film_factor_more_wear_on_a_hot_day() -> None:
    fluid = get_fluid("MIL-PRF-5606")
    mu_ref = float(fluid.dynamic_viscosity_pa_s(40.0))
    hot, cold = (float(film_factor(fluid.dynamic_viscosity_pa_s(t), mu_ref, 0.5)) for t in (90, 0))
    assert hot > 1.0 > cold


def test_unit_debris_draws_are_seeded_and_spread() -> None:
    a = draw_unit_debris(SRC, np.random.default_rng(3))
    assert a == draw_unit_debris(SRC, np.random.default_rng(3))
    many = [draw_unit_debris(SRC, np.random.default_rng(i)) for i in range(200)]
    k = np.log([u.wear_factor[0] for u in many])
    assert k.std() == pytest.approx(SRC.wear_coefficient_rel_std, rel=0.2)
    assert all(u.wear_factor[2] == 1.0 for u in many)  # the ingress is no wear


def test_a_bad_table_entry_names_its_field(tmp_path: Path) -> None:
    from importlib import resources

    text = resources.files("pcm_phm.scenarios").joinpath("debris_sources.toml").read_text()
    bad = tmp_path / "d.toml"
    bad.write_text(
        text.replace("slipper_residual = { value = 0.05", "slipper_residual = { value = 1.5")
    )
    with pytest.raises(InputError, match=r"pump\.slipper_residual.*1\.5.*share in \[0, 1\]"):
        load_debris_sources(bad)
    bad.write_text(text.replace("pump_gsd = { value = 1.8", "pump_gsd = { value = 0.9"))
    with pytest.raises(InputError, match=r"sizes\.pump_gsd"):
        load_debris_sources(bad)
    assert load_debris_sources(None) == SRC


def test_the_lp_indicator_latches_and_holds_below_its_lockout() -> None:
    from pcm_phm.simulation import lp_indicator

    dp = np.array([1.0, 5.0, 2.0, 1.0])
    np.testing.assert_array_equal(lp_indicator(dp, 40.0, 4.0, 35.0), [False, True, True, True])
    assert not lp_indicator(dp, 20.0, 4.0, 35.0).any()  # cold: the thermal lockout holds it


def test_an_lp_filter_clog_pops_its_indicator_in_a_high_flow_phase_only_when_warm() -> None:
    """The LP filter's ΔP scales with the return flow: a clog at its range's end (the bypass
    margin at rated flow) trips the 70 psid indicator in a manoeuvre's flow when the oil is
    above the lockout, not when it is below it, and never without the fault."""
    from pcm_phm.physics.faults import FAULT_KINDS, severity_range
    from pcm_phm.physics.params import default_params
    from pcm_phm.simulation import simulate

    _, hi = severity_range(FAULT_KINDS["lp_filter_clog"], None, default_params())
    fault = [f"lp_filter_clog:{hi!r}"]
    warm = simulate(0.0, "manoeuvre", 0.5, 1, faults=fault, temperature_c=45.0)
    cold = simulate(0.0, "manoeuvre", 0.5, 1, faults=fault, temperature_c=20.0)
    clean = simulate(0.0, "manoeuvre", 0.5, 1, temperature_c=45.0)
    assert warm.sensors["lp_filter_indicator"].any()
    assert not cold.sensors["lp_filter_indicator"].any()
    assert not clean.sensors["lp_filter_indicator"].any()
    # the reservoir holds its nominal fill in a snapshot: the level switch reads normal
    assert not clean.sensors["oil_level_switch"].any()


def test_servicing_tops_up_at_the_level_switch_and_every_source_sums_to_the_capture() -> None:
    from pcm_phm.scenarios.missions import UnitUsage, default_missions
    from pcm_phm.scenarios.usage import Servicing, fly

    lib = default_missions()
    usage = UnitUsage(dict(lib.fleet.mission_mix), 1.0, 1.0)
    keys = [(m, p) for m in lib.missions for p in lib.mission(m).phases]
    rates = {k: np.array([2e-12, 1e-12]) for k in keys}
    capture = np.array([0.7, 0.06, 0.99])
    serv = Servicing(2e-6, 2.5e-4, 2e-7)
    log = fly(usage, lib, rates, 2000.0, np.random.default_rng(4), capture=capture, servicing=serv)
    assert log.generated_m3 is not None and log.top_ups_fh is not None
    # a top-up every 0.25 L / 2 mL/fh = 125 fh (at the end of the flight that crosses it)
    gaps = np.diff(np.concatenate([[0.0], log.top_ups_fh]))
    assert (gaps >= 125.0 - 1e-9).all() and (gaps < 125.0 + 10.0).all()
    lost = 2e-6 * log.top_ups_fh[-1]
    assert log.generated_at(float(log.top_ups_fh[-1]) + 1e-9)[2] == pytest.approx(lost * 2e-7)
    # the HP filter's total is each source's captured share summed, knot by knot
    np.testing.assert_allclose(log.generated_m3 @ capture, log.wear_m3, rtol=1e-12)
    t = float(log.end_fh[-1])  # no activity spread, no film factor: the rate times the hours
    assert log.generated_at(t)[0] == pytest.approx(2e-12 * t, rel=1e-9)
    assert log.generated_at(t)[1] == pytest.approx(1e-12 * t, rel=1e-9)


def test_the_film_table_follows_the_law() -> None:
    """The flight log's film factor (a table of the law at 1 K steps) against the law itself, at
    the thermal model's oil temperatures of random flights and phases."""
    from pcm_phm.campaigns.trajectories import _film
    from pcm_phm.scenarios.conditions import default_conditions
    from pcm_phm.scenarios.missions import default_missions
    from pcm_phm.scenarios.usage import ThermalModel

    fluid, conds, thermal = get_fluid("MIL-PRF-5606"), default_conditions(), ThermalModel()
    film = _film(conds, thermal, fluid, SRC)
    mu_ref = float(fluid.dynamic_viscosity_pa_s(SRC.film_reference_c))
    rng = np.random.default_rng(0)
    phases = [p for m in default_missions().missions.values() for p in m.phases.values()]
    for _ in range(300):
        ph = phases[int(rng.integers(len(phases)))]
        amb, mid = float(rng.uniform(-40, 49)), float(rng.uniform(0, 5000))
        oil = thermal.oil_c(amb, conds[ph.condition].oil_temperature_mean_c, mid)
        exact = float(film_factor(fluid.dynamic_viscosity_pa_s(oil), mu_ref, SRC.film_exponent))
        assert film(ph, amb, mid) == pytest.approx(exact, rel=1.2e-4)  # FILM_GRID_C's claim


def test_wide_size_distributions_stay_finite_and_bad_vibration_levels_are_named(
    tmp_path: Path,
) -> None:
    """Where both filters pass nearly everything (the finest nodes of a wide distribution), the
    loop's ratio is taken in beta - 1: no NaN; a typo in a condition of the vibration table is
    refused with the entry named."""
    import dataclasses
    from importlib import resources

    wide = dataclasses.replace(SRC, pump_gsd=4.0, actuators_gsd=4.0, ingress_gsd=4.0)
    share, d32 = source_transport(wide)
    assert np.isfinite(share).all() and np.isfinite(d32).all() and (share > 0).all()
    d = np.array([1e-9, 1e-8])
    before, after = hp_capture_probability(d, SRC)
    a = (SRC.hp_rated_beta - 1) * (d / SRC.hp_rated_diameter_m) ** SRC.beta_slope
    b = (SRC.lp_rated_beta - 1) * (d / SRC.lp_rated_diameter_m) ** SRC.beta_slope
    np.testing.assert_allclose(before, a * (1 + b) / (a + b + a * b), rtol=1e-6)
    text = resources.files("pcm_phm.scenarios").joinpath("debris_sources.toml").read_text()
    bad = tmp_path / "d.toml"
    bad.write_text(text.replace("cruise = 0.15", "cruse = 0.15"))
    with pytest.raises(InputError, match=r"nrev_g\.cruse"):
        load_debris_sources(bad)
    bad.write_text(
        text.replace("film_reference_c = { value = 40.0", "film_reference_c = { value = -10.0")
    )
    assert load_debris_sources(bad).film_reference_c == -10.0


def test_fly_refuses_source_arguments_without_their_shares() -> None:
    from pcm_phm.scenarios.missions import UnitUsage, default_missions
    from pcm_phm.scenarios.usage import Servicing, fly

    lib = default_missions()
    usage = UnitUsage(dict(lib.fleet.mission_mix), 1.0, 1.0)
    keys = [(m, p) for m in lib.missions for p in lib.mission(m).phases]
    rates = {k: np.array([2e-12, 1e-12]) for k in keys}
    serv = Servicing(2e-6, 2.5e-4, 2e-7)
    rng = np.random.default_rng(1)
    with pytest.raises(InputError, match="capture"):
        fly(usage, lib, rates, 10.0, rng, servicing=serv)
    with pytest.raises(InputError, match="capture.*3 shares"):
        fly(usage, lib, rates, 10.0, rng, capture=np.array([0.7, 0.1]), servicing=serv)
