"""Fuzzed inputs: mutated real and generated exports end in a parsed take or the format error, never another
exception; through the command line, in exit 0 with a correct canonical CSV or exit 2 with one error line."""
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import mocap_io
from mocap_io import MocapFormatError, Take
from pipeline.benchmarks.mocap_fuzz import BYTE_OPS, OPS, judge, mutate, sources
from pipeline.benchmarks.mocap_fuzz_binary import BINARY_OPS, mutate_binary

DATA = Path(__file__).resolve().parents[1] / "data"
SOURCES = sorted(p for p in DATA.glob("*.csv") if p.stat().st_size < 200_000)
GARBAGE = ["", "nan", "abc", "1e999", "-", '"', ",,,", "\t", "Frame", "Rigid Body", "1.23", "0", "ä€", "\x00"]


@pytest.fixture(scope="module")
def fuzz_sources(tmp_path_factory):
    return sources(DATA, np.random.default_rng(0), tmp_path_factory.mktemp("sources"))


@st.composite
def mutated(draw):
    src = draw(st.sampled_from(SOURCES))
    lines = src.read_text(encoding="utf-8-sig").splitlines()[:80]
    for _ in range(draw(st.integers(1, 4))):
        op = draw(st.sampled_from(["drop", "dup", "cell", "truncate", "delcell", "insert"]))
        if not lines:
            break
        i = draw(st.integers(0, len(lines) - 1))
        if op == "drop":
            del lines[i]
        elif op == "dup":
            lines.insert(i, lines[i])
        elif op == "truncate":
            lines[i] = lines[i][: draw(st.integers(0, max(len(lines[i]) - 1, 0)))]
            lines = lines[: i + 1]
        else:
            sep = "\t" if "\t" in lines[i] else ","
            cells = lines[i].split(sep)
            j = draw(st.integers(0, len(cells) - 1))
            if op == "cell":
                cells[j] = draw(st.sampled_from(GARBAGE))
            elif op == "delcell":
                del cells[j]
            else:
                cells.insert(j, draw(st.sampled_from(GARBAGE)))
            lines[i] = sep.join(cells)
    return src.name, "\n".join(lines) + "\n"


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(case=mutated())
def test_mutated_files_parse_or_raise_the_format_error(tmp_path, case):
    name, text = case
    p = tmp_path / name
    p.write_text(text)
    try:
        take = mocap_io.read(p, units="auto")
    except MocapFormatError as e:
        assert "\n" not in str(e) and str(p) in str(e)
    else:
        assert isinstance(take, Take)
        for b in take.bodies.values():
            assert np.all(np.isfinite(b.times_s)) and np.all(np.diff(b.times_s) > 0)


@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(seed=st.integers(0, 2**32 - 1), which=st.integers(0, 10_000), info=st.booleans())
def test_command_line_ends_clean_on_every_mutation(tmp_path, fuzz_sources, seed, which, info):
    name, text, n_bodies = fuzz_sources[which % len(fuzz_sources)]
    case = mutate(name, text, np.random.default_rng(seed), n_bodies)
    v = judge(case, tmp_path, "info" if info else "convert")
    assert v.ok, (case.ops, case.args, v)


@pytest.mark.parametrize("op", OPS)
def test_each_mutation_class_ends_clean(tmp_path, fuzz_sources, op):
    rng = np.random.default_rng(OPS.index(op))
    kinds = set()
    for k in range(3 * len(fuzz_sources)):
        name, text, n_bodies = fuzz_sources[k % len(fuzz_sources)]
        case = mutate(name, text, rng, n_bodies, ops=(op,))
        v = judge(case, tmp_path)
        assert v.ok, (name, case.args, v)
        kinds.add(v.kind)
    assert kinds  # every case was judged


def test_the_written_bytes_carry_each_line_end_mark_and_encoding(fuzz_sources, tmp_path):
    """The fuzzer's byte mutations happen: mixed line ends (lone CRs too), a byte-order mark, latin-1, UTF-16,
    and every such case ends clean."""
    rng = np.random.default_rng(5)
    seen = set()
    for k in range(400):
        name, text, n_bodies = fuzz_sources[k % len(fuzz_sources)]
        case = mutate(name, text, rng, n_bodies, ops=())
        seen |= set(case.ops) & set(BYTE_OPS)
        if "mixed_eol" in case.ops and "utf16" not in case.ops:
            assert b"\r" in case.data
        assert judge(case, tmp_path).ok, (name, case.ops)
    assert seen == set(BYTE_OPS)


def test_bags_and_c3d_files_end_clean_under_every_mutation(tmp_path):
    rng = np.random.default_rng(11)
    seen, kinds = set(), set()
    for _ in range(120):
        case = mutate_binary(rng, tmp_path)
        v = judge(case, tmp_path, "info" if rng.random() < 0.2 else "convert")
        assert v.ok, (case.name, case.ops, case.args, v)
        seen |= set(case.ops)
        kinds.add(v.kind)
    assert seen == set(BINARY_OPS) and kinds == {"exit0", "exit2"}
