"""Parameter protocol over real UDP with pymavlink: list, read, set, refusals, persistence.

The expected table is the binary's own (`sitl param-table --format json`, tests/fw_table.py), so
the vehicle is checked against the table the firmware is built from.
"""

import math

import pytest

import fw_table
from uauv import params as pl


def _table():
    rows = fw_table.read_table()
    if not rows:
        pytest.fail("sitl param-table lists no parameters")
    return rows


def _settable(kind):
    """A parameter of `kind` with a range and a value inside it that differs from the default."""
    # Navigation rows first: the vehicle-model rows (VEH_*) are set by the SITL from the plant.
    rows = sorted(_table(), key=lambda r: r.group != "nav")
    for r in rows:
        if r.kind != kind or r.min == r.max:
            continue
        if kind == "int":
            for v in (r.default + 1, r.default - 1):
                if r.min <= v <= r.max:
                    return r, v
        else:
            hi = min(r.max, abs(r.default) * 2 + 1.0)
            v = r.default + (hi - r.default) * 0.37 if hi > r.default else (r.default + r.min) / 2
            if r.min <= v <= r.max and v != r.default:
                return r, float(v)
    pytest.fail("no %s parameter with a range in the firmware table" % kind)


def _bounded_real():
    for r in sorted(_table(), key=lambda r: r.group != "nav"):
        if r.kind == "real" and r.max < 1e30:
            return r
    pytest.fail("no REAL32 parameter with a finite maximum in the firmware table")


def test_list_has_every_firmware_parameter_with_count_and_index(module_vehicle):
    ps = module_vehicle.fetch_params()
    table = _table()
    assert len(ps) == len(table), "vehicle lists %d parameters, firmware table has %d" % (len(ps), len(table))
    by_index = sorted(ps.values(), key=lambda p: p.index)
    assert [p.index for p in by_index] == list(range(len(table)))
    assert {p.count for p in ps.values()} == {len(table)}, "param_count not constant"
    for row, p in zip(table, by_index):
        assert p.name == row.name, "index %d: vehicle says %s, table says %s" % (p.index, p.name, row.name)
        assert len(p.name) <= 16
        want = pl.REAL32 if row.kind == "real" else pl.INT32
        assert p.type == want, "%s: type %d, expected %d" % (p.name, p.type, want)
        if row.group != "control":
            # Control defaults may be overridden by params/controller.toml at boot. The vehicle
            # rows are set from the vehicle file, the bundled params/chen2019.toml here, which
            # their defaults are built from: equal too.
            assert p.value == pytest.approx(row.default, rel=1e-6, abs=1e-6), p.name


def test_read_by_name_and_by_index(module_vehicle):
    row = _table()[-1]
    p = module_vehicle.get_param(row.name)
    by_idx = module_vehicle._locked(_read_index, len(_table()) - 1)
    assert by_idx is not None, "no PARAM_VALUE for index %d (%s)" % (len(_table()) - 1, row.name)
    assert by_idx.name == row.name and by_idx.value == p


def _read_index(conn, idx):
    conn.mav.param_request_read_send(conn.target_system, conn.target_component, b"", idx)
    return pl._recv_param(conn, 3.0, index=idx)


def test_set_real32_is_echoed_and_read_back(module_vehicle):
    row, value = _settable("real")
    echo = module_vehicle.set_param(row.name, value)
    assert echo.name == row.name and echo.type == pl.REAL32
    assert echo.value == pytest.approx(value, rel=1e-6)
    assert module_vehicle.get_param(row.name) == pytest.approx(value, rel=1e-6)


def test_set_int32_bytewise(module_vehicle):
    row, value = _settable("int")
    echo = module_vehicle.set_param(row.name, value)
    assert echo.type == pl.INT32
    assert echo.value == value, "INT32 %s: sent %d byte-wise, vehicle echoed %r" % (row.name, value, echo.value)


@pytest.mark.parametrize("bad", ["above_max", "nan", "inf", "-inf"])
def test_refused_value_echoes_the_old_one(module_vehicle, bad):
    row = _bounded_real()
    old = module_vehicle.get_param(row.name)
    value = {"above_max": row.max * 2 + 1.0 if row.max > 0 else row.max + 1.0,
             "nan": float("nan"), "inf": float("inf"), "-inf": float("-inf")}[bad]
    echo = module_vehicle.set_param(row.name, value)
    assert echo.value == old, "%s = %r refused? vehicle echoed %r, old value %r" % (row.name, value, echo.value, old)
    assert module_vehicle.get_param(row.name) == old


def test_refusal_is_explained_in_statustext(module_vehicle):
    """Bad input gets a clear error (brief): the refusal names the parameter."""
    row = _bounded_real()
    n0 = len(module_vehicle.state.statustexts)
    module_vehicle.set_param(row.name, row.max * 2 + 1.0 if row.max > 0 else row.max + 1.0)
    module_vehicle.wait_time(0.5)
    texts = [t for (_ts, _s, t) in module_vehicle.state.statustexts[n0:]]
    assert any(row.name in t for t in texts), "no STATUSTEXT naming %s after refusal; saw %r" % (row.name, texts)


def test_int32_fraction_refused(module_vehicle):
    row, _ = _settable("int")
    old = module_vehicle.get_param(row.name)
    conn = module_vehicle.conn
    # 1.5 sent as a REAL32-typed value for an INT32 parameter: neither encoding makes it whole.
    with module_vehicle._lock:
        conn.mav.param_set_send(conn.target_system, conn.target_component, row.name.encode(),
                                1.5, pl.REAL32)
        echo = pl._recv_param(conn, 3.0, name=row.name)
    assert echo is not None, "no PARAM_VALUE echo for a refused PARAM_SET"
    assert echo.value == old and echo.type == pl.INT32


def test_unknown_name_changes_nothing(module_vehicle):
    before = module_vehicle.fetch_params()
    conn = module_vehicle.conn
    with module_vehicle._lock:
        conn.mav.param_set_send(conn.target_system, conn.target_component, b"NO_SUCH_PARAM", 1.0, pl.REAL32)
        # The vehicle answers PARAM_ERROR DOES_NOT_EXIST at once, never a PARAM_VALUE echo.
        with pytest.raises(pl.UnknownParam):
            pl._recv_param(conn, 1.5, name="NO_SUCH_PARAM")
    after = module_vehicle.fetch_params()
    assert {k: p.value for k, p in after.items()} == {k: p.value for k, p in before.items()}


def test_values_persist_across_restart_and_wipe_resets(sitl_factory):
    sitl = sitl_factory()
    v = sitl.connect()
    row, value = _settable("real")
    irow, ivalue = _settable("int")
    assert v.set_param(row.name, value).value == pytest.approx(value, rel=1e-6)
    assert v.set_param(irow.name, ivalue).value == ivalue
    v = sitl.restart()
    assert v.get_param(row.name) == pytest.approx(value, rel=1e-6), "REAL32 value lost across restart"
    assert v.get_param(irow.name) == ivalue, "INT32 value lost across restart"
    assert (sitl.data_dir / "params.toml").exists()
    sitl.wipe = True
    v = sitl.restart()
    assert v.get_param(row.name) != pytest.approx(value, rel=1e-6), "-w did not wipe the stored value"
    assert v.get_param(irow.name) != ivalue
    assert math.isfinite(v.get_param(row.name))


def test_broken_store_file_is_refused_and_kept(sitl_factory):
    """A params.toml that is not TOML stops the start with an error and is left untouched."""
    sitl = sitl_factory()
    path = sitl.data_dir / "params.toml"
    path.write_text("this is = = not toml [\n")
    sitl.start(gcs_port=1)  # nothing listens: we only want the exit
    try:
        rc = sitl.proc.wait(30)
    except Exception:
        pytest.fail("SITL kept running with a broken params.toml")
    assert rc != 0
    assert "params.toml" in sitl.stderr_tail(50)
    assert path.read_text() == "this is = = not toml [\n"
