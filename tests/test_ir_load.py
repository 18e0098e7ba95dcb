"""ir.json is untrusted input: IR.from_dict checks every field's type, range and relation, so a
tampered IR gets one `IR: ...` line and exit 2, never a crash or a traceback (D1, D16)."""

from __future__ import annotations

import copy
import json
import shutil

import pytest
from _cli import one_error_line, run_cli
from _tamper import set_path
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from spill_hls.errors import SpillHlsError
from spill_hls.ir import IR, OPS, Op, load_ir


@pytest.fixture(scope="module")
def projects(tmp_path_factory):
    root = tmp_path_factory.mktemp("ir")
    from spill_hls.cli import main

    for name in ("gru16", "pid"):
        assert main(["convert", f"builtin:{name}", "-o", str(root / name)]) == 0
    return root


def _ir_dict(projects, name="gru16"):
    return json.loads((projects / name / "ir.json").read_text())


def _refused(d, needle):
    with pytest.raises(SpillHlsError) as e:
        IR.from_dict(d)
    msg = str(e.value)
    assert msg.startswith("IR") and "\n" not in msg and len(msg) < 400, msg
    assert needle in msg, msg
    return msg


def test_round_trip_is_identical(projects):
    for name in ("gru16", "pid"):
        text = (projects / name / "ir.json").read_text()
        assert load_ir(projects / name).to_json().strip() == text.strip()


def test_d1_table_index_precision_too_wide_refused_by_verify(projects, tmp_path, capsys):
    """D1: was SIGSEGV (1 << 42 in 32 bits let a 2^42-entry index through to the table read)."""
    p = tmp_path / "p"
    shutil.copytree(projects / "gru16", p)
    d = json.loads((p / "ir.json").read_text())
    d["tables"][0]["index_precision"] = "ap_ufixed<42,4,AP_RND,AP_SAT>"
    (p / "ir.json").write_text(json.dumps(d))
    line = one_error_line(capsys, "verify", p, "--spills", "4", "--csim-spills", "0")
    assert "IR: table sigmoid: index precision" in line


@pytest.mark.parametrize(
    "index",
    [
        "ap_fixed<10,4,AP_RND,AP_SAT>",
        "ap_ufixed<9,4,AP_RND,AP_SAT>",
        "ap_ufixed<10,4,AP_TRN,AP_SAT>",
        "ap_ufixed<10,5,AP_RND,AP_SAT>",
    ],
)
def test_table_index_precision_must_match_its_size_and_range(projects, index):
    d = _ir_dict(projects)
    d["tables"][0]["index_precision"] = index
    _refused(d, "expected ap_ufixed<10,4,AP_RND,AP_SAT> for 1024 entries over +-8")


def test_table_size_must_match_its_values(projects):
    d = _ir_dict(projects)
    d["tables"][0]["size"] = 2048
    _refused(d, "table sigmoid")


@pytest.mark.parametrize(
    "path, value, needle",
    [
        (("layers", 2, "accum"), "ap_fixed<128,64>", "wider than 64 bits"),
        (("tensors", 1, "size"), "16", "tensors[1].size: expected a 64-bit integer, got a string"),
        (("layers", 0, "reuse_factor"), "1", "layers[0].reuse_factor: expected a 64-bit integer"),
        (("layers", 0, "reuse_factor"), 10**21, "layers[0].reuse_factor: expected a 64-bit integer"),
        (("layers", 0, "reuse_factor"), 1 << 40, "reuse factor"),
        (("target", "clock_period_ns"), "5", "target.clock_period_ns: expected a finite number"),
        # D5 (3.42) through ir.json: a 1e-300 ns clock passed with a 10^300-cycle latency
        (("target", "clock_period_ns"), 1e-300, "clock period 1e-300 ns outside [0.5, 1000)"),
        (("target", "clock_period_ns"), 0.49, "clock period"),
        (("target", "clock_period_ns"), 1000.0, "clock period"),
        (("output", "feedback"), "nope", "output feedback 'nope' is not a tensor"),
        (("output", "precision"), "ap_fixed<99999999999,8>", "out of range"),
        (("output", "precision"), "ap_fixed<020,8>", "octal"),
        (("input_precision",), "ap_fixed<16,-200>", "+-60"),
        (("layers", 2, "activation"), "ap_fixed<16,-200,AP_RND,AP_SAT>", "+-60"),
        (("layers", 0, "weight", "raw", 0), 2.5, "expected a 64-bit integer"),
        (("layers", 0, "weight", "raw", 0), 1 << 40, "raw value outside"),
        (("layers", 0, "weight"), None, "layers[0].weight: expected an object, got null"),
        (("layers", 0, "op"), ["dense"], "unknown op"),
        (("layers",), 5, "layers: expected an array"),
        (("layers", 0, "inputs"), [], "no inputs"),
        (("tables", 0, "range"), 1e300, "range"),
        (("tables", 0), [], "tables[0]: expected an object, got an array"),
        (("version",), 2, "version"),
    ],
)
def test_tampered_field_is_one_line(projects, path, value, needle):
    d = _ir_dict(projects)
    set_path(d, path, value)
    _refused(d, needle)


def test_extra_huge_state_tensor_refused(projects):
    for size in (2 * 10**9, 10**12, 4.0):
        d = _ir_dict(projects)
        d["tensors"].append({"name": "big", "size": size, "precision": "ap_fixed<16,6>", "role": "state"})
        _refused(d, "big" if isinstance(size, int) else "size")


def test_pid_integral_naming_no_tensor(projects):
    d = _ir_dict(projects, "pid")
    d["layers"][0]["integral"] = "nope"
    _refused(d, "pid: 'nope' is not a tensor")


def test_every_key_is_named_when_missing(projects):
    """Every field, none defaulted (review of 2026-12-25: without a GRU's `sigmoid`, `tanh` or
    `recurrent_reuse_factor` ir.json verified PASS on defaults)."""
    d0 = _ir_dict(projects)
    for k in ("name", "kind", "tensors", "tables", "output", "target", "input_precision", "source"):
        d = copy.deepcopy(d0)
        del d[k]
        _refused(d, f"missing field '{k}'")
    for k in d0["target"]:
        d = copy.deepcopy(d0)
        del d["target"][k]
        _refused(d, f"ir.target: missing field '{k}'")
    d = copy.deepcopy(d0)
    del d["output"]["feedback"]
    _refused(d, "ir.output: missing field 'feedback'")
    assert "gru" in [ly["op"] for ly in d0["layers"]]
    for i, ly in enumerate(d0["layers"]):
        for k in ly:
            if k == "op":  # the dispatch: "unknown op"
                continue
            d = copy.deepcopy(d0)
            del d["layers"][i][k]
            _refused(d, f"layers[{i}]: missing field '{k}'")
    d = copy.deepcopy(d0)
    del d["tables"][0]["values"]["raw"]
    _refused(d, "tables[0].values: missing field 'raw'")


@pytest.mark.parametrize("text", ["[" * 200000, b"\xff{}", '{"format": NaN}', "", '{"a": 1e999999}'])
def test_unreadable_ir_files(tmp_path, text):
    p = tmp_path / "ir.json"
    p.write_bytes(text if isinstance(text, bytes) else text.encode())
    with pytest.raises(SpillHlsError) as e:
        load_ir(p)
    assert "\n" not in str(e.value)


def test_table_range_nan_in_json_refused(projects, tmp_path):
    text = (projects / "gru16" / "ir.json").read_text().replace('"range": 8.0', '"range": NaN', 1)
    assert "NaN" in text
    (tmp_path / "ir.json").write_text(text)
    with pytest.raises(SpillHlsError, match="NaN"):
        load_ir(tmp_path)


def test_every_op_knows_its_classes_and_products(projects):
    ir = load_ir(projects / "gru16")
    for ly in ir.layers:
        assert isinstance(ly, Op) and OPS[ly.op] is type(ly)
        assert ly.products() >= 1 and 1 <= ly.multipliers() <= ly.products()
    cell = next(ly for ly in ir.layers if ly.op == "gru")
    assert cell.products() == 3 * 16 * 32 + 3 * 16 * 16
    assert sum(c.size for ly in ir.layers for c in ly.constants()) == 2449
    pid = load_ir(projects / "pid").layers[0]
    assert [c.size for c in pid.constants()] == [3, 1]


def test_ops_are_keyword_only():
    with pytest.raises(TypeError):
        OPS["dense"]("head", ["e"], "y", 1, "ap_fixed<16,6>", 1, 1, "linear", None, None)  # type: ignore[call-arg]


_JSON = st.recursive(
    st.none()
    | st.booleans()
    | st.integers(-(2**70), 2**70)
    | st.floats(allow_nan=False)
    | st.text(max_size=12)
    | st.sampled_from(["ap_fixed<16,6>", "ap_ufixed<10,4,AP_RND,AP_SAT>", "e", "h"]),
    lambda inner: st.lists(inner, max_size=3) | st.dictionaries(st.text(max_size=6), inner, max_size=3),
    max_leaves=6,
)


def _paths(o, prefix=()):
    yield prefix
    if isinstance(o, dict):
        for k, v in o.items():
            yield from _paths(v, (*prefix, k))
    elif isinstance(o, list) and not (o and all(type(x) in (int, float) for x in o)):
        for i, v in enumerate(o):
            yield from _paths(v, (*prefix, i))


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(data=st.data())
def test_fuzz_ir_loader(projects, data):
    """Mutated ir.json (a field deleted, replaced by any JSON value, or a list emptied): either a
    valid IR or one SpillHlsError line, never another exception."""
    name = data.draw(st.sampled_from(["gru16", "pid"]))
    d = _ir_dict(projects, name)
    for _ in range(data.draw(st.integers(1, 3))):
        paths = [p for p in _paths(d) if p]
        path = data.draw(st.sampled_from(paths))
        node = d
        for k in path[:-1]:
            node = node[k]
        action = data.draw(st.sampled_from(["delete", "replace"]))
        if action == "delete" and isinstance(node, dict):
            del node[path[-1]]
        else:
            node[path[-1]] = data.draw(_JSON)
    try:
        ir = IR.from_dict(d)
    except SpillHlsError as exc:
        assert "\n" not in str(exc)
    else:
        assert IR.from_dict(json.loads(ir.to_json())).to_json() == ir.to_json()


def test_verify_turns_an_emulator_refusal_into_one_line(projects, tmp_path, capsys):
    """What only the C++ side checks (the emulator's 126-bit intermediates) is one line too."""
    p = tmp_path / "p"
    shutil.copytree(projects / "gru16", p)
    d = json.loads((p / "ir.json").read_text())
    for t in d["tensors"]:
        if t["name"] == "h":
            t["precision"] = "ap_fixed<64,4>"  # 60 fraction bits ...
    d["layers"][3]["weight"]["precision"] = "ap_fixed<53,-7>"  # ... times 60: a 139-bit sum in `head`
    (p / "ir.json").write_text(json.dumps(d))
    code, _, err = run_cli(capsys, "verify", p, "--spills", "2", "--csim-spills", "0")
    assert code == 2 and err.strip().startswith("error: IR") and len(err.strip().splitlines()) == 1, err


def test_ir_package_imports_no_torch_and_no_jinja():
    import subprocess
    import sys

    code = (
        "import sys, spill_hls.ir; bad = [m for m in ('torch', 'jinja2', 'spill_hls.convert', "
        "'spill_hls.verify') if m in sys.modules]; print(bad); sys.exit(1 if bad else 0)"
    )
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert r.returncode == 0, r.stdout + r.stderr


def test_reuse_factor_beyond_a_cpp_int_refused_at_convert(capsys, tmp_path):
    """D9: ReuseFactor 10^21 converted, then the csim did not compile (overflow in a C++ int)."""
    cfg = tmp_path / "rf.yaml"
    cfg.write_text("Model:\n  ReuseFactor: 1000000000000000000000\n")
    line = one_error_line(capsys, "convert", "builtin:gru16", "--config", cfg, "-o", tmp_path / "p")
    assert "reuse factor" in line and "2147483647" in line


def test_emulator_limits_refused_at_convert(capsys, tmp_path):
    """D9: what only the emulator's rule knows (a 154-bit intermediate in `head`) is refused by
    convert with that rule, not left to verify."""
    cfg = tmp_path / "c.yaml"
    cfg.write_text(
        "LayerName:\n  cell: {Precision: {state: 'ap_fixed<64,4>'}}\n"
        "  head: {Precision: {weight: 'ap_fixed<53,-7>', accum: 'ap_fixed<64,32>'}}\n"
    )
    line = one_error_line(capsys, "convert", "builtin:gru16", "--config", cfg, "-o", tmp_path / "p")
    assert "IR: emulator: head: an intermediate result needs" in line and "126" in line
    assert not (tmp_path / "p").exists()
