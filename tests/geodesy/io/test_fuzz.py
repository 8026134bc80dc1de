"""Mutated and random files: every reader returns a correct set or raises its typed error."""

from __future__ import annotations

import tempfile
from pathlib import Path

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from geodesy import GeodesyError
from geodesy.io import read_stations

DATA = Path(__file__).resolve().parents[3] / "data"
SAMPLES = {
    "sinex/auspos_str1_excerpt.snx": None,
    "sinex/istanbul_1997-10.snx": None,
    "istanbul_1998-03.csv": None,
    "ngl/COVE.tenv3": 2010.5708,
    "ngl/AREQ.IGS08.txyz2": 1996.0027,
    "pbo/AB11.pos": 2006.552,
}


@st.composite
def mutations(draw):
    name = draw(st.sampled_from(sorted(SAMPLES)))
    lines = (DATA / name).read_text().splitlines()
    for _ in range(draw(st.integers(1, 4))):
        op = draw(st.sampled_from(["delete", "duplicate", "swap", "truncate", "char", "cut"]))
        if not lines:
            break
        i = draw(st.integers(0, len(lines) - 1))
        if op == "delete":
            del lines[i]
        elif op == "duplicate":
            lines.insert(i, lines[i])
        elif op == "swap":
            j = draw(st.integers(0, len(lines) - 1))
            lines[i], lines[j] = lines[j], lines[i]
        elif op == "truncate":
            lines = lines[:i]
        elif op == "cut" and lines[i]:
            k = draw(st.integers(0, len(lines[i])))
            lines[i] = lines[i][:k]
        elif lines[i]:
            k = draw(st.integers(0, len(lines[i]) - 1))
            c = draw(st.sampled_from(list("0123456789-+.E :DxX\t")))
            lines[i] = lines[i][:k] + c + lines[i][k + 1 :]
    return name, "\n".join(lines) + "\n"


def _check(text: str | bytes, suffix: str, epoch) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        p = Path(tmp) / f"f{suffix}"
        p.write_bytes(text if isinstance(text, bytes) else text.encode())
        try:
            s = read_stations(p, epoch=epoch)
        except GeodesyError:
            return  # the typed error: fine
        assert len(s.ids) == len(set(s.ids)) == s.xyz.shape[0] >= 1
        assert np.all(np.isfinite(s.xyz)) and np.all(np.isfinite(s.cov))
        assert np.all(np.linalg.eigvalsh(s.cov)[:, 0] >= -1e-12 * np.abs(s.cov).max())


@settings(max_examples=300, deadline=2000, suppress_health_check=[HealthCheck.too_slow])
@given(mutations())
def test_mutated_files(case) -> None:
    name, text = case
    _check(text, Path(name).suffix, SAMPLES[name])


@settings(max_examples=100, deadline=2000)
@given(st.binary(max_size=400), st.sampled_from([".snx", ".csv", ".tenv3", ".pos"]))
def test_random_bytes(data: bytes, suffix: str) -> None:
    _check(data, suffix, 2020.0)


@settings(max_examples=100, deadline=2000)
@given(st.text(alphabet=st.characters(codec="ascii"), max_size=400))
def test_random_text_with_a_sinex_header(text: str) -> None:
    _check(
        "%=SNX 2.02 TST 24:001:00000 TST 24:001:00000 24:001:86370 P 00003 2 S\n" + text,
        ".snx",
        None,
    )
