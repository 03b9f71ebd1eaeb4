"""Counter-based streams: random access is exact, streams are distinct."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from acqsim.streams import BlockStream, StreamKind, Terminal, field_stream, stream_key, stream_seed

KEY = stream_key(2024, 1, 2, 0, 3)
LO, HI = -3000, 5000  # the reference draw spans negative and positive blocks
BLOCK = 256
REF = BlockStream(KEY, BLOCK)
REF_NORMALS = REF.normals(LO, HI)
REF_GAMMAS = REF.gammas(2.56, LO, HI)


@settings(max_examples=200, deadline=None)
@given(st.integers(LO, HI), st.integers(0, 1500))
def test_any_slice_equals_long_draw_bitwise(start: int, length: int) -> None:
    stop = min(start + length, HI)
    s = BlockStream(KEY, BLOCK)  # fresh stream: no state shared with the reference
    np.testing.assert_array_equal(s.normals(start, stop), REF_NORMALS[start - LO : stop - LO])
    np.testing.assert_array_equal(s.gammas(2.56, start, stop), REF_GAMMAS[start - LO : stop - LO])


def test_consecutive_calls_on_one_stream_match() -> None:
    # Overlapping and disjoint requests on the same object (exercises the last-block cache).
    s = BlockStream(KEY, BLOCK)
    for a, b in [(10, 300), (200, 260), (-700, -1), (4000, 4999), (250, 257), (-1, 1)]:
        np.testing.assert_array_equal(s.normals(a, b), REF_NORMALS[a - LO : b - LO])


@pytest.mark.parametrize("block", [0, 1, 7, -1, -2, -12])
def test_block_is_the_documented_philox_draw(block: int) -> None:
    lane = 3
    s = BlockStream(KEY, BLOCK, lane)
    counter = np.array([0, 0, lane, block % 2**64], dtype=np.uint64)
    expect = np.random.Generator(np.random.Philox(key=KEY, counter=counter)).standard_normal(BLOCK)
    np.testing.assert_array_equal(s.normals(block * BLOCK, (block + 1) * BLOCK), expect)
    counter[1] = 1
    expect_g = np.random.Generator(np.random.Philox(key=KEY, counter=counter)).standard_gamma(
        4.39, BLOCK
    )
    np.testing.assert_array_equal(s.gammas(4.39, block * BLOCK, (block + 1) * BLOCK), expect_g)


def test_negative_indices_are_distinct_entries() -> None:
    # Block -1 must not repeat block 0 (or any nearby block): history before the field
    # start is new noise, not a copy.
    before = REF_NORMALS[-BLOCK - LO : -LO]
    for b in range(0, 4):
        after = REF_NORMALS[b * BLOCK - LO : (b + 1) * BLOCK - LO]
        assert not np.any(before == after)


def test_distinct_keys_lanes_and_distributions() -> None:
    n = 4096
    a = BlockStream(stream_key(1, 0, 0)).normals(0, n)
    others = [
        BlockStream(stream_key(1, 0, 1)).normals(0, n),  # another path
        BlockStream(stream_key(2, 0, 0)).normals(0, n),  # another seed
        BlockStream(stream_key(1, 0, 0), lane=1).normals(0, n),  # another lane
        BlockStream(stream_key(1, 0, 0)).gammas(1.0, 0, n) - 1.0,  # another distribution
    ]
    for b in others:
        assert not np.any(a == b)
        # Independent N(0,1) sequences: |r| < 4/sqrt(n) = 0.0625 fails with p ~ 6e-5.
        assert abs(np.corrcoef(a, b)[0, 1]) < 4 / np.sqrt(n)


def test_block_size_is_part_of_the_definition() -> None:
    # Same key, other block size: block 0 starts at the same counter (the first 512
    # entries agree), every later block differs. Documented; a run fixes one size.
    a = BlockStream(stream_key(1), 1024).normals(0, 4096)
    b = BlockStream(stream_key(1), 512).normals(0, 4096)
    np.testing.assert_array_equal(a[:512], b[:512])
    assert not np.any(a[512:] == b[512:])


def test_normal_and_gamma_moments() -> None:
    # 2e5 draws: SE of the mean 1/sqrt(n) = 2.2e-3, of the variance sqrt(2/n) = 3.2e-3;
    # gamma(k): mean k, variance k. Bounds at 4 SE (fixed seed; fails only if biased).
    n = 200_000
    s = BlockStream(stream_key(5))
    z = s.normals(-n // 2, n // 2)
    assert abs(z.mean()) < 4 / np.sqrt(n)
    assert abs(z.var() - 1) < 4 * np.sqrt(2 / n)
    k = 2.56
    g = s.gammas(k, 0, n)
    assert abs(g.mean() - k) < 4 * np.sqrt(k / n)
    assert np.all(g > 0)


def test_results_are_fresh_arrays() -> None:
    s = BlockStream(KEY, BLOCK)
    first = s.normals(0, 10)
    first[:] = 0.0
    np.testing.assert_array_equal(s.normals(0, 10), REF_NORMALS[-LO : 10 - LO])


def test_stream_key() -> None:
    k = stream_key(7, 1, 2, 3, 4)
    assert k.dtype == np.uint64 and k.shape == (2,)
    np.testing.assert_array_equal(k, stream_key(7, 1, 2, 3, 4))
    assert not np.array_equal(k, stream_key(7, 1, 2, 4, 3))
    with pytest.raises(ValueError, match="non-negative"):
        stream_key(7, -1)


def test_bad_arguments() -> None:
    s = BlockStream(KEY)
    assert s.normals(5, 5).shape == (0,)
    with pytest.raises(ValueError, match="stop"):
        s.normals(5, 4)
    with pytest.raises(ValueError, match="shape"):
        s.gammas(0.0, 0, 3)
    with pytest.raises(ValueError, match="block_size"):
        BlockStream(KEY, 0)
    with pytest.raises(ValueError, match="key"):
        BlockStream(np.zeros(3, dtype=np.uint64))


def test_terminal_partner() -> None:
    assert Terminal.ONE.partner() is Terminal.TWO
    assert Terminal.TWO.partner() is Terminal.ONE
    assert [int(t) for t in Terminal] == [1, 2]
    assert Terminal(1) == 1 and Terminal(2).partner() == 1


def test_stream_kinds_keep_the_historic_keys() -> None:
    # block streams: SeedSequence([seed, trial, field, link, number]); draws: spawn_key
    for kind, number in (
        (StreamKind.VIBRATION_X, 0),
        (StreamKind.VIBRATION_Y, 1),
        (StreamKind.TURBULENCE, 2),
    ):
        np.testing.assert_array_equal(
            field_stream(9, 3, 4, Terminal.TWO, kind).key, stream_key(9, 3, 4, 2, number)
        )
    for kind, number in ((StreamKind.POINTING, 0), (StreamKind.FIELD_OF_VIEW, 1)):
        seq = stream_seed(9, 3, 4, 1, kind)
        ref = np.random.SeedSequence(9, spawn_key=(3, 4, 1, number))
        assert seq.generate_state(4).tolist() == ref.generate_state(4).tolist()
    with pytest.raises(ValueError, match="single draw"):
        field_stream(9, 3, 4, 1, StreamKind.POINTING)
    with pytest.raises(ValueError):
        stream_seed(9, -1, 4, 1, StreamKind.TURBULENCE)
