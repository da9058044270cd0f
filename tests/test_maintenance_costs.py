"""The maintenance cost table: every entry with a value, a unit and a source; clear errors."""

from __future__ import annotations

from dataclasses import fields
from pathlib import Path

import pytest

from pcm_phm.errors import InputError
from pcm_phm.maintenance.costs import DEFAULT_COSTS, CostTable, load_costs


def test_default_table_loads_with_units_and_sources() -> None:
    c = load_costs()
    names = [f.name for f in fields(CostTable) if f.name not in ("units", "sources")]
    assert set(c.units) == set(c.sources) == set(names)
    for name in names:
        assert getattr(c, name) >= 0
        assert c.units[name] and c.sources[name]
        unit = c.units[name]  # the unit is in the field's name
        suffix = {"EUR": "_eur", "EUR/h": "_eur_per_h", "h": "_h"}[unit]
        assert name.endswith(suffix), (name, unit)
    assert c.to_json()["element_eur"] == {
        "value": c.element_eur, "unit": "EUR", "source": c.sources["element_eur"],
    }  # fmt: skip


def test_replacement_costs_by_kind_by_hand() -> None:
    c = load_costs()
    base = c.element_eur + c.labour_rate_eur_per_h * c.replacement_labour_h
    assert c.replacement_eur("inspection") == base + c.downtime_eur_per_h * 0.0
    assert (
        c.replacement_eur("check") == base + c.downtime_eur_per_h * c.check_replacement_downtime_h
    )
    assert c.replacement_eur("unscheduled") == (
        base + c.unscheduled_removal_eur + c.downtime_eur_per_h * c.unscheduled_downtime_h
    )
    assert c.failure_eur() == c.replacement_eur("unscheduled") + c.in_flight_event_eur
    with pytest.raises(InputError, match="kind='planned'"):
        c.replacement_eur("planned")


def test_bad_tables_are_user_errors(tmp_path: Path) -> None:
    with pytest.raises(InputError, match="costs="):
        load_costs(tmp_path / "none.toml")
    text = DEFAULT_COSTS.read_text()
    bad = tmp_path / "bad.toml"
    bad.write_text(
        text.replace(
            'element_eur = { value = 350.0, unit = "EUR", source',
            'element_eur = { value = -1.0, unit = "EUR", source',
        )
    )
    with pytest.raises(InputError, match="costs.element_eur=-1.0"):
        load_costs(bad)
    bad.write_text(text + '\nlunch_eur = { value = 1.0, unit = "EUR", source = "x" }\n')
    with pytest.raises(InputError, match="lunch_eur"):
        load_costs(bad)
    bad.write_text('[costs]\nelement_eur = { value = 1.0, unit = "EUR" }\n')
    with pytest.raises(InputError, match="value, unit, source"):
        load_costs(bad)
