"""Replacement policies on hand-made lives: counts computed by hand, the oracle's limits, seeds,
the Weibull fit and optimum against a direct computation."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import integrate, optimize

from pcm_phm.errors import InputError
from pcm_phm.maintenance.costs import load_costs
from pcm_phm.maintenance.fleet import FleetLives, FleetSpec, draw_histories, simulate_fleet
from pcm_phm.maintenance.policies import (
    CBMRisk,
    ConditionBased,
    Indicator,
    Oracle,
    Scheduled,
    check_policies,
    conditional_eol_risk,
    fit_weibull,
    weibull_optimal_interval,
)

COSTS = load_costs()
# 600 fh/year over 300 days: a pre-flight check every 2 fh; an inspection every 100 fh (50 checks)
ONE = FleetSpec(helicopters=1, years=1.0, inspection_interval_fh=100.0)


def test_scheduled_before_every_end_of_life_by_hand() -> None:
    lives = FleetLives.from_lives([250.0])
    o = simulate_fleet(Scheduled(200.0, ONE), lives, ONE, COSTS)
    # 600 fh: removals at 200, 400, 600 fh, each at an inspection (no downtime)
    assert o.total("fh") == 600.0
    assert o.total("planned_removals") == 3 and o.total("in_flight_events") == 0
    m = o.metrics()
    assert m["life_used_fraction"] == pytest.approx(200.0 / 250.0)
    assert m["cost_per_fh"] == pytest.approx(3 * COSTS.replacement_eur("inspection") / 600.0)
    assert m["availability"] == 1.0


def test_scheduled_after_an_end_of_life_by_hand() -> None:
    lives = FleetLives.from_lives([250.0])
    o = simulate_fleet(Scheduled(300.0, ONE), lives, ONE, COSTS)
    # 1st element: due at 300 fh > EoL 250 -> in-flight event, removed at the next check (252 fh);
    # 2nd (from 252 fh): due at 552, done at the 500 fh inspection (age 248 < 250);
    # 3rd (from 500 fh): EoL at 750 fh, after the 600 fh of service: flying, no event.
    assert o.total("in_flight_events") == 1 and o.total("unscheduled_removals") == 1
    assert o.total("planned_removals") == 1
    assert o.total("fh") == pytest.approx(600.0)
    assert o.total("fh_beyond_eol") == pytest.approx(2.0)
    assert o.total("life_used_fh") == pytest.approx(250.0 + 248.0)
    assert o.total("downtime_h") == COSTS.unscheduled_downtime_h
    cost = COSTS.failure_eur() + COSTS.replacement_eur("inspection")
    m = o.metrics()
    assert m["cost_per_fh"] == pytest.approx(cost / 600.0)
    assert m["in_flight_events_per_1e5_fh"] == pytest.approx(1e5 / 600.0)
    assert m["availability"] == pytest.approx(1 - COSTS.unscheduled_downtime_h / 8760.0)


def test_indicator_runs_every_element_to_its_end_of_life() -> None:
    lives = FleetLives.from_lives([99.0])
    o = simulate_fleet(Indicator(), lives, ONE, COSTS)
    # EoL at 99 fh, removal at the check at 100 fh: six elements in 600 fh, all events
    assert o.total("in_flight_events") == 6 == o.total("unscheduled_removals")
    assert o.metrics()["life_used_fraction"] == 1.0
    assert o.total("fh_beyond_eol") == pytest.approx(6 * 1.0)


def test_oracle_last_check_and_last_inspection() -> None:
    lives = FleetLives.from_lives([250.0])
    o = simulate_fleet(Oracle(lives, ONE, "check"), lives, ONE, COSTS)
    # EoL exactly on the check at 250 fh: the last check before it is at 248 fh
    assert o.total("in_flight_events") == 0
    assert o.total("planned_removals") == 2  # at 248 and 496 fh; the third would be at 744
    assert o.metrics()["life_used_fraction"] == pytest.approx(248.0 / 250.0)
    oi = simulate_fleet(Oracle(lives, ONE, "inspection"), lives, ONE, COSTS)
    assert oi.total("in_flight_events") == 0  # at 200, 400, 600 fh (inspections)
    assert oi.total("planned_removals") == 3 and oi.total("downtime_h") == 0.0


def _perfect_predictions(eol: np.ndarray, step: float = 10.0) -> FleetLives:
    """Predictions that know the truth: P(RUL <= h) = 1[eol - t <= h], from t = 100 fh."""
    base = FleetLives.from_lives(eol, step)
    hz = np.array([5.0, 10.0, 20.0, 50.0, 100.0, 150.0, 200.0, 300.0])
    times = [np.arange(100.0, e, step) for e in eol]
    cdf = [(e - t[:, None] <= hz[None, :]).astype(float) for e, t in zip(eol, times, strict=True)]
    return FleetLives(base.history_id, base.eol_fh, times, cdf, hz, step)


def test_oracle_has_no_event_and_the_most_life_used_on_random_lives() -> None:
    rng = np.random.default_rng(4)
    lives = _perfect_predictions(rng.uniform(400.0, 1500.0, 20))
    spec = FleetSpec(helicopters=10, years=5.0)
    draws = draw_histories(spec, lives.n)
    risk = CBMRisk.of(lives, spec, 10.0)
    policies = [Scheduled(t, spec) for t in (300.0, 600.0, 900.0)] + [
        ConditionBased(p, risk, spec) for p in (0.01, 0.5)
    ]
    oracle = simulate_fleet(Oracle(lives, spec), lives, spec, COSTS, draws).metrics()
    assert oracle["in_flight_events_per_1e5_fh"] == 0.0
    for pol in policies:
        m = simulate_fleet(pol, lives, spec, COSTS, draws).metrics()
        assert m["life_used_fraction"] <= oracle["life_used_fraction"]
    cbm = simulate_fleet(ConditionBased(0.01, risk, spec), lives, spec, COSTS, draws).metrics()
    assert cbm["in_flight_events_per_1e5_fh"] == 0.0  # perfect predictions: never too late


def test_same_seed_same_fleet_and_result() -> None:
    lives = FleetLives.from_lives([300.0, 700.0, 1100.0])
    a = FleetSpec(helicopters=5, years=3.0, seed=3)
    b = FleetSpec(helicopters=5, years=3.0, seed=4)
    assert np.array_equal(draw_histories(a, 3), draw_histories(a, 3))
    assert not np.array_equal(draw_histories(a, 3), draw_histories(b, 3))
    r1 = simulate_fleet(Scheduled(500.0, a), lives, a, COSTS).sums
    r2 = simulate_fleet(Scheduled(500.0, a), lives, a, COSTS).sums
    assert np.array_equal(r1, r2)
    # the i-th element of a helicopter uses the same history whatever the policy: element 0
    d = draw_histories(a, 3)
    ind = simulate_fleet(Indicator(), lives, a, COSTS, d)
    assert ind.total("fh") == pytest.approx(5 * 3 * 600.0)


def test_conditional_risk_uses_the_latest_prediction_and_survival() -> None:
    # one prediction at t = 100 fh: RUL uniform on [0, 200] fh -> F(h) = h / 200
    base = FleetLives.from_lives([300.0])
    hz = np.array([100.0, 200.0, 300.0])
    lives = FleetLives(
        base.history_id, base.eol_fh, [np.array([100.0])], [np.array([[0.5, 1.0, 1.0]])], hz, 10.0
    )
    r = conditional_eol_risk(lives, ONE, 12.0)[0]
    assert np.isnan(r[:50]).all()  # before the first prediction: no risk known
    assert r[50] == pytest.approx(12.0 / 200.0)  # at 100 fh
    # at 140 fh: (F(52) - F(40)) / (1 - F(40)) = (0.26 - 0.2) / 0.8
    assert r[70] == pytest.approx(0.06 / 0.8)


def test_bad_policy_inputs() -> None:
    with pytest.raises(InputError, match="interval_fh=-100"):
        Scheduled(-100.0, ONE)
    with pytest.raises(InputError, match="policies='sheduled'"):
        check_policies("sheduled,oracle")
    assert check_policies("oracle, scheduled,oracle") == ("oracle", "scheduled")
    with pytest.raises(InputError, match="inspection_interval_fh=101"):
        FleetSpec(inspection_interval_fh=101.0)
    lives = _perfect_predictions(np.array([500.0]))
    with pytest.raises(InputError, match="margin_fh"):
        CBMRisk.of(lives, ONE, 250.0)
    with pytest.raises(InputError, match="p=1.5"):
        ConditionBased(1.5, CBMRisk.of(lives, ONE, 10.0), ONE)


def test_weibull_fit_recovers_known_parameters() -> None:
    rng = np.random.default_rng(12)
    lives = 1200.0 * rng.weibull(3.5, 400)
    alpha, beta, a_ci, b_ci = fit_weibull(lives)
    assert a_ci[0] <= 1200.0 <= a_ci[1] and a_ci[0] <= alpha <= a_ci[1]
    assert b_ci[0] <= 3.5 <= b_ci[1]
    assert alpha == pytest.approx(1200.0, rel=0.05) and beta == pytest.approx(3.5, rel=0.1)


def test_weibull_optimum_minimises_the_age_replacement_cost_rate() -> None:
    rng = np.random.default_rng(5)
    lives = 1000.0 * rng.weibull(3.0, 200)
    w = weibull_optimal_interval(lives, 450.0, 27450.0)

    def rate(T: float) -> float:
        R = lambda t: np.exp(-((t / w.alpha_fh) ** w.beta))  # noqa: E731
        return (450.0 * R(T) + 27450.0 * (1 - R(T))) / integrate.quad(R, 0.0, T)[0]

    best = optimize.minimize_scalar(rate, bounds=(10.0, 3000.0), method="bounded")
    assert w.interval_fh == pytest.approx(best.x, rel=0.02)
    assert w.cost_rate_eur_per_fh == pytest.approx(best.fun, rel=0.01)
