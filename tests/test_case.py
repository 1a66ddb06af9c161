"""Case files: loading, overrides, derived quantities and clear errors for bad input."""

from __future__ import annotations

import tomllib
from pathlib import Path

import pytest

from sphdfib.case import CaseError, load_case, parse_case, read_toml

CASES = Path(__file__).resolve().parents[1] / "cases"
ALL_CASES = sorted(CASES.glob("*.toml"))


@pytest.mark.parametrize("path", ALL_CASES, ids=lambda p: p.stem)
def test_bundled_cases_load_and_round_trip(path):
    case = load_case(path)
    again = parse_case(tomllib.loads(case.to_toml()))
    assert again == case
    assert case.dt > 0 and case.n_steps > 0 and case.c0 > 0


def test_bundled_case_set_is_complete():
    names = {p.stem for p in ALL_CASES}
    assert {"poiseuille", "couette", "taylor_green", "hydrostatic_tank", "cavity_re100",
            "cavity_re1000", "quickstart"} <= names


def test_derived_quantities_follow_method_md():
    case = load_case(CASES / "cavity_re100.toml")
    assert case.nu == pytest.approx(0.01)
    assert case.h == pytest.approx(2.0 * case.dx)
    assert case.c0 == pytest.approx(10.0)  # 10 x the lid speed
    assert case.dt == pytest.approx(0.25 * case.h / (case.c0 + 1.0))
    assert case.wall_layers == 4  # ceil(2h/dx)
    tank = load_case(CASES / "hydrostatic_tank.toml")
    assert tank.c0 == pytest.approx(10.0)  # 10 sqrt(g H)


def test_overrides_apply_with_toml_types():
    case = load_case(CASES / "poiseuille.toml", ["numerics.spacing=0.0125", "case.name=coarse",
                                                  "fluid.body_force=[1.6, 0.0]", "numerics.wall_model=forced"])
    assert case.dx == 0.0125 and case.case.name == "coarse" and case.fluid.body_force == (1.6, 0.0)
    assert case.numerics.wall_model == "forced"


BAD = [
    ("fluid.reynolds=-1", "fluid.reynolds"),
    ("fluid.reynolds=0", "fluid.reynolds"),
    ("numerics.h_over_dx=0.5", "numerics.h_over_dx"),
    ("numerics.spacing=0.6", "numerics.spacing"),
    ("numerics.spacing='a'", "numerics.spacing"),
    ("numerics.typo=1", "numerics.typo: unknown key"),
    ("walls.top.velocity=[0.0, 1.0]", "walls.top.velocity must be tangential"),
    ("walls.top.profile='parabolic'", "walls.top.profile"),
    ("walls.top.profile='regularised'", "walls.top.profile = 'regularised' needs the wall to end at two corners"),
    ("numerics.density_diffusion='foo'", "numerics.density_diffusion"),
    ("time.end=0", "time.end"),
]


@pytest.mark.parametrize("override, expected", BAD)
def test_bad_values_name_the_field(override, expected):
    with pytest.raises(CaseError) as info:
        load_case(CASES / "poiseuille.toml", [override])
    assert expected in str(info.value)


def test_structural_errors(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_bytes(b"\xff\xfe garbage")
    with pytest.raises(CaseError, match="not UTF-8"):
        read_toml(bad)
    bad.write_text("[fluid\nreynolds = 1")
    with pytest.raises(CaseError, match="malformed TOML"):
        read_toml(bad)
    bad.write_text("")
    with pytest.raises(CaseError, match="empty"):
        read_toml(bad)
    with pytest.raises(CaseError, match="no such case file"):
        read_toml(tmp_path / "missing.toml")
    bad.write_text("[fluid]\nreynolds = 10\n")
    with pytest.raises(CaseError, match="numerics: required field is missing"):
        load_case(bad)
    bad.write_text("[fluid]\nreynolds = 10\nviscosity = 0.1\n[numerics]\nspacing = 0.05\n[time]\nend = 1\n")
    with pytest.raises(CaseError, match="exactly one of fluid.reynolds or fluid.viscosity"):
        load_case(bad)


def test_periodic_with_walls_and_lid_without_lid_rejected():
    with pytest.raises(CaseError, match="walls.left/right cannot be combined"):
        load_case(CASES / "poiseuille.toml", ["walls.left.velocity=[0.0, 0.0]"])
    with pytest.raises(CaseError, match="periodic length"):
        load_case(CASES / "poiseuille.toml", ["domain.length=0.1"])


def test_override_syntax_errors():
    with pytest.raises(CaseError, match="expected section.key=value"):
        load_case(CASES / "poiseuille.toml", ["numerics.spacing"])
    with pytest.raises(CaseError, match="must name a section and a field"):
        load_case(CASES / "poiseuille.toml", ["spacing=0.1"])


def test_fluid_between_two_walls_needs_a_whole_number_of_spacings():
    # 1/0.00707107 = 141.4 columns: the lattice would leave 0.4 dx more at the far wall
    with pytest.raises(CaseError, match=r"numerics.spacing = 0.00707107.*domain.length = 1 between the left "
                                        r"and right walls.*141.4.*1/142 = 0.00704225 or 1/141 = 0.0070922"):
        load_case(CASES / "cavity_re100.toml", ["numerics.spacing=0.00707107"])
    load_case(CASES / "cavity_re100.toml", [f"numerics.spacing={1 / 141!r}"])
    # a free surface leaves the height unconstrained (air above the water), not the walled length
    load_case(CASES / "hydrostatic_tank.toml", ["domain.height=1.013"])
    with pytest.raises(CaseError, match="domain.length = 1.013 between the left and right walls"):
        load_case(CASES / "hydrostatic_tank.toml", ["domain.length=1.013"])
