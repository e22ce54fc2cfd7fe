"""ParamSpec / ParamStore: declaration, validation, indices, listeners, persistence."""

import json
import math

import pytest

from fsw.cobot.params import ALL as FSW_PARAMS
from fsw.core.params import FLOAT, INT, ParamError, ParamSpec, ParamStore, fparam, iparam
from sim_bridge.params import ALL as SIM_PARAMS


@pytest.fixture
def fsw():
    return ParamStore(FSW_PARAMS)


@pytest.fixture
def sim():
    return ParamStore(SIM_PARAMS)


# --- declaration -------------------------------------------------------------------------------

@pytest.mark.parametrize("specs", [FSW_PARAMS, SIM_PARAMS], ids=["fsw", "sim"])
def test_declared_parameters_are_consistent(specs):
    store = ParamStore(specs)
    assert len(store) == len(specs)
    assert store.names() == [s.name for s in specs]
    for s in specs:
        assert len(s.name) <= 16 and s.name.isascii()
        assert s.type in (FLOAT, INT)
        assert s.min <= s.default <= s.max
        assert store[s.name] == s.default
        assert type(store[s.name]) is (int if s.type == INT else float)


def test_fsw_and_sim_names_do_not_collide():
    assert not {s.name for s in FSW_PARAMS} & {s.name for s in SIM_PARAMS}


def test_px4_names_and_defaults(fsw):
    assert fsw["MIS_TAKEOFF_ALT"] == 2.5
    assert fsw["MC_ROLL_P"] == 6.5
    assert fsw.spec("MAV_SYS_ID").type == INT
    assert fsw.spec("MPC_XY_P").type == FLOAT


def test_duplicate_declaration_refused():
    spec = fparam("A", 1.0, 0.0, 2.0, "", "")
    with pytest.raises(ValueError, match="twice"):
        ParamStore([spec, spec])


@pytest.mark.parametrize("args", [
    ("X" * 17, FLOAT, 0.0, 0.0, 1.0),           # name too long for MAVLink param_id
    ("TEMP_\u00b0C", FLOAT, 0.0, 0.0, 1.0),      # not ASCII
    ("A", "double", 0.0, 0.0, 1.0),              # unknown type
    ("A", FLOAT, 2.0, 0.0, 1.0),                 # default above max
    ("A", FLOAT, -1.0, 0.0, 1.0),                # default below min
    ("A", FLOAT, math.nan, 0.0, 1.0),            # NaN default
])
def test_bad_spec_refused(args):
    with pytest.raises(ValueError):
        ParamSpec(*args, "", "")


def test_sixteen_character_name_is_allowed():
    assert ParamSpec("X" * 16, FLOAT, 0.0, 0.0, 1.0, "", "").name == "X" * 16


def test_iparam_and_fparam_types():
    assert isinstance(iparam("I", 3, 0, 5, "", "").default, int)
    assert isinstance(fparam("F", 3, 0, 5, "", "").default, float)


# --- indices -----------------------------------------------------------------------------------

def test_indices_are_declaration_order_and_stable(fsw):
    for i, spec in enumerate(FSW_PARAMS):
        assert fsw.index(spec.name) == i
        assert fsw.name_at(i) == spec.name
    fsw.set("MPC_XY_P", 1.5)
    assert [fsw.name_at(i) for i in range(len(fsw))] == [s.name for s in FSW_PARAMS]


@pytest.mark.parametrize("index", [-1, len(FSW_PARAMS), 10_000])
def test_name_at_out_of_range(fsw, index):
    with pytest.raises(ParamError):
        fsw.name_at(index)


def test_unknown_names(fsw):
    assert "NO_SUCH_PARAM" not in fsw
    assert "MPC_XY_P" in fsw
    with pytest.raises(ParamError, match="unknown parameter NO_SUCH_PARAM"):
        fsw.set("NO_SUCH_PARAM", 1.0)
    with pytest.raises(KeyError):
        fsw["NO_SUCH_PARAM"]


# --- validation --------------------------------------------------------------------------------

def test_float_param_accepts_int_and_stores_float(fsw):
    assert fsw.set("MPC_XY_P", 2) == 2.0
    assert type(fsw["MPC_XY_P"]) is float


def test_int_param_accepts_integral_float_and_stores_int(fsw):
    assert fsw.set("MAV_SYS_ID", 7.0) == 7
    assert type(fsw["MAV_SYS_ID"]) is int


def test_int_param_refuses_fraction(fsw):
    with pytest.raises(ParamError, match="integer"):
        fsw.set("MAV_SYS_ID", 2.5)
    assert fsw["MAV_SYS_ID"] == 1


@pytest.mark.parametrize("name", ["MPC_XY_P", "MAV_SYS_ID"])
def test_nan_refused(fsw, name):
    before = fsw[name]
    with pytest.raises(ParamError, match="(?i)nan"):
        fsw.set(name, math.nan)
    assert fsw[name] == before


@pytest.mark.parametrize("name,value", [
    ("MPC_XY_P", 5.0001), ("MPC_XY_P", -0.1),
    ("MAV_SYS_ID", 0), ("MAV_SYS_ID", 251), ("BAT_LOW_THR", 0.1),
])
def test_out_of_range_refused_with_reason(fsw, name, value):
    before = fsw[name]
    with pytest.raises(ParamError) as exc:
        fsw.set(name, value)
    assert name in str(exc.value) and "outside" in str(exc.value)
    assert fsw[name] == before


@pytest.mark.parametrize("name", ["MPC_XY_P", "MAV_SYS_ID", "SIM_SEED"])
def test_range_ends_are_inclusive(fsw, sim, name):
    store = fsw if name in fsw else sim
    spec = store.spec(name)
    assert store.set(name, spec.max) == spec.max
    assert store.set(name, spec.min) == spec.min


def test_validate_does_not_store(fsw):
    assert fsw.validate("MPC_XY_P", 3) == 3.0
    assert fsw["MPC_XY_P"] == 0.95


# --- listeners ---------------------------------------------------------------------------------

def test_listeners_called_on_change_only(fsw):
    calls = []
    fsw.on_change(lambda n, v: calls.append((n, v)))
    other = []
    fsw.on_change(lambda n, v: other.append(n))
    fsw.set("MPC_XY_P", 1.25)
    assert calls == [("MPC_XY_P", 1.25)] and other == ["MPC_XY_P"]
    fsw.set("MPC_XY_P", 1.25)  # same value: no notification
    assert len(calls) == 1
    with pytest.raises(ParamError):
        fsw.set("MPC_XY_P", 99.0)  # refused: no notification
    assert len(calls) == 1
    fsw.set("MAV_SYS_ID", 3.0)
    assert calls[-1] == ("MAV_SYS_ID", 3) and type(calls[-1][1]) is int


# --- persistence -------------------------------------------------------------------------------

def test_persist_and_reload(tmp_path):
    path = tmp_path / "params.json"
    store = ParamStore(FSW_PARAMS, path)
    assert not path.exists()  # nothing written until something changes
    store.set("MPC_XY_P", 1.5)
    store.set("MAV_SYS_ID", 42)
    saved = json.loads(path.read_text())
    assert saved == {"MAV_SYS_ID": 42, "MPC_XY_P": 1.5}  # only non-defaults
    again = ParamStore(FSW_PARAMS, path)
    assert again["MPC_XY_P"] == 1.5
    assert again["MAV_SYS_ID"] == 42 and type(again["MAV_SYS_ID"]) is int
    assert again["MPC_Z_P"] == 1.0
    assert not (tmp_path / "params.tmp").exists()


def test_back_to_default_is_dropped_from_file(tmp_path):
    path = tmp_path / "p.json"
    store = ParamStore(FSW_PARAMS, path)
    store.set("MPC_XY_P", 1.5)
    store.set("MPC_XY_P", 0.95)
    assert json.loads(path.read_text()) == {}
    assert ParamStore(FSW_PARAMS, path)["MPC_XY_P"] == 0.95


def test_load_ignores_unknown_invalid_and_out_of_range(tmp_path):
    path = tmp_path / "p.json"
    path.write_text(json.dumps({
        "GONE_PARAM": 1.0, "MPC_XY_P": 99.0, "MAV_SYS_ID": 2.5, "MPC_Z_P": "abc",
        "MPC_XY_VEL_MAX": 4.0, "BAT1_N_CELLS": 4,
    }))
    store = ParamStore(FSW_PARAMS, path)
    assert store["MPC_XY_P"] == 0.95
    assert store["MAV_SYS_ID"] == 1
    assert store["MPC_Z_P"] == 1.0
    assert store["MPC_XY_VEL_MAX"] == 4.0
    assert store["BAT1_N_CELLS"] == 4
    assert "GONE_PARAM" not in store


@pytest.mark.parametrize("text", ["{not json", "[1, 2]", "", "null"])
def test_unreadable_file_leaves_defaults(tmp_path, text):
    path = tmp_path / "p.json"
    path.write_text(text)
    store = ParamStore(FSW_PARAMS, path)
    assert all(store[s.name] == s.default for s in FSW_PARAMS)


def test_no_path_never_writes(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    store = ParamStore(SIM_PARAMS)
    store.set("SIM_RHO", 1.2)
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("value", [math.inf, -math.inf])
def test_infinite_refused(fsw, value):
    for name in ("MPC_XY_P", "MAV_SYS_ID"):
        before = fsw[name]
        with pytest.raises(ParamError, match="not a finite value"):
            fsw.set(name, value)
        assert fsw[name] == before
