"""Property tests: mutated case files always give exit code 2, one message naming the field,
no traceback and nothing written (hypothesis generates the mutations)."""

from __future__ import annotations

import tomllib
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from typer.testing import CliRunner

from sphdfib.case import Case, CaseError, dict_to_toml, parse_case
from sphdfib.cli import app

CASES = Path(__file__).resolve().parents[1] / "cases"
BASES = ["poiseuille", "cavity_re100", "hydrostatic_tank", "dutsch_kc5_re100"]
runner = CliRunner()
SETTINGS = settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])


def _leaves(data, prefix=()):
    for k, v in data.items():
        if isinstance(v, dict):
            yield from _leaves(v, prefix + (k,))
        else:
            yield prefix + (k,), v


def _set(data, path, value):
    node = data
    for p in path[:-1]:
        node = node[p]
    node[path[-1]] = value


@pytest.fixture(autouse=True)
def _no_compute(monkeypatch):
    """A mutation that slips through validation must fail the test at once, not start a run."""
    import sphdfib.runner

    def refuse(*args, **kwargs):
        raise AssertionError("a mutated case passed validation and a run started")

    monkeypatch.setattr(sphdfib.runner, "run_case", refuse)


def _invoke(tmp_path, text: bytes | str):
    f = tmp_path / "case.toml"
    f.write_bytes(text if isinstance(text, bytes) else text.encode())
    out = tmp_path / "out"
    res = runner.invoke(app, ["run", str(f), "--out", str(out), "--no-post"])
    return res, out


def _assert_clean_failure(res, out, field: str | None = None):
    assert res.exit_code == 2, res.output
    assert "Traceback" not in res.output and res.exception is None or isinstance(res.exception, SystemExit)
    assert res.output.strip().startswith("error:")
    if field is not None:
        assert field in res.output, (field, res.output)
    assert not out.exists()


def _base(name):
    return tomllib.loads((CASES / f"{name}.toml").read_text())


WRONG_TYPES = st.sampled_from(["not-a-number", [1, "x"], {"nested": 1}, True]) 


@SETTINGS
@given(base=st.sampled_from(BASES), data=st.data(), bad=WRONG_TYPES)
def test_wrong_type_names_the_field(tmp_path, base, data, bad):
    case = _base(base)
    numeric = [(p, v) for p, v in _leaves(case) if isinstance(v, (int, float)) and not isinstance(v, bool)]
    path, _ = data.draw(st.sampled_from(numeric))
    _set(case, path, bad)
    res, out = _invoke(tmp_path, dict_to_toml(case))
    _assert_clean_failure(res, out, ".".join(path[:2]) if path[0] in ("bodies", "probes", "walls") else ".".join(path))


NEGATIVE_FIELDS = [("fluid", "reynolds"), ("numerics", "spacing"), ("numerics", "h_over_dx"), ("time", "end"),
                   ("domain", "length"), ("domain", "height"), ("numerics", "cfl"), ("numerics", "delta"),
                   ("output", "timeseries_every"), ("numerics", "sound_speed"), ("numerics", "time_step")]
#: fields for which a huge value is also invalid (Re = 1e9 is merely inviscid, for example)
HUGE_INVALID = {("numerics", "spacing"), ("numerics", "h_over_dx"), ("time", "end"), ("domain", "length"),
                ("domain", "height"), ("numerics", "cfl"), ("numerics", "delta"), ("numerics", "sound_speed"),
                ("numerics", "time_step")}


@SETTINGS
@given(base=st.sampled_from(BASES), field=st.sampled_from(NEGATIVE_FIELDS),
       value=st.one_of(st.floats(max_value=0.0, allow_nan=False), st.floats(min_value=1e9, max_value=1e300)))
def test_out_of_range_names_the_field(tmp_path, base, field, value):
    case = _base(base)
    if field == ("numerics", "delta") and value == 0.0:
        value = -1.0  # delta = 0 is allowed (no diffusion)
    if field == ("output", "timeseries_every"):
        value = int(min(value, 0)) if abs(value) < 1e18 else -1
    if value > 0 and field not in HUGE_INVALID:
        value = -value
    case.setdefault(field[0], {})[field[1]] = value
    res, out = _invoke(tmp_path, dict_to_toml(case))
    # a huge value may be rejected by a cross-field check that names its own fields
    _assert_clean_failure(res, out, None if value > 0 else ".".join(field))
    if value > 0:
        assert field[0] in res.output or "numerics" in res.output


@SETTINGS
@given(base=st.sampled_from(BASES), data=st.data(),
       key=st.from_regex(r"[a-z][a-z_]{2,12}", fullmatch=True))
def test_unknown_key_is_named(tmp_path, base, data, key):
    case = _base(base)
    section = data.draw(st.sampled_from(["case", "fluid", "numerics", "time", "output", "domain"]))
    known = set(Case.model_fields[section].annotation.model_fields)
    if key in known:
        key = key + "_typo"
    case.setdefault(section, {})[key] = 1.0
    res, out = _invoke(tmp_path, dict_to_toml(case))
    _assert_clean_failure(res, out, f"{section}.{key}: unknown key")


@SETTINGS
@given(base=st.sampled_from(BASES), section=st.sampled_from(["fluid", "numerics", "time"]))
def test_missing_section_is_named(tmp_path, base, section):
    case = _base(base)
    del case[section]
    res, out = _invoke(tmp_path, dict_to_toml(case))
    _assert_clean_failure(res, out, f"{section}: required field is missing")


@SETTINGS
@given(base=st.sampled_from(BASES), data=st.data(), junk=st.text(alphabet="[]=\"'{},#\n", min_size=1, max_size=6))
def test_malformed_toml_or_garbage_is_a_clean_failure(tmp_path, base, data, junk):
    text = (CASES / f"{base}.toml").read_text()
    pos = data.draw(st.integers(0, len(text)))
    mutated = text[:pos] + junk + text[pos:]
    try:
        parsed = tomllib.loads(mutated)
    except tomllib.TOMLDecodeError:
        parsed = None
    if parsed is not None:
        try:
            parse_case(parsed)
            return  # the junk happened to be harmless (a comment, a blank line)
        except CaseError:
            pass
    res, out = _invoke(tmp_path, mutated)
    _assert_clean_failure(res, out, "malformed TOML" if parsed is None else None)


@settings(max_examples=50, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(blob=st.binary(min_size=1, max_size=64).filter(lambda b: not _is_utf8(b)))
def test_non_utf8_bytes(tmp_path, blob):
    res, out = _invoke(tmp_path, blob)
    _assert_clean_failure(res, out, "not UTF-8")


def _is_utf8(b: bytes) -> bool:
    try:
        b.decode("utf-8")
        return True
    except UnicodeDecodeError:
        return False


def test_empty_file(tmp_path):
    res, out = _invoke(tmp_path, "")
    _assert_clean_failure(res, out, "empty")
