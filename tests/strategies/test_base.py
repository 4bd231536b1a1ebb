"""strategies/base.py: packing of parameters into ``prm`` and the memory convention."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from dualmotor_cli.strategies.base import MEM_LAMBDA, MEM_SIGN, N_MEM, Strategy, param_index


@dataclass(frozen=True)
class _Params:
    mode: str = field(default="b", metadata={"choices": ("a", "b", "c")})
    gain: float = 2.5
    on: bool = True
    count: int = 3
    limit: float | None = None


def _dummy(sig, prm, mem):
    return 0.0, 0.0


def test_params_array_packs_choices_bools_ints_and_null():
    s = Strategy("dummy", _dummy, _Params, "doc")
    prm = s.params_array(_Params())
    assert prm.dtype == np.float64
    assert list(prm[:4]) == [1.0, 2.5, 1.0, 3.0]
    assert math.isnan(prm[4])
    assert list(s.params_array(_Params(mode="c", on=False, limit=0.5))) == [2.0, 2.5, 0.0, 3.0, 0.5]


def test_params_array_of_no_parameters_is_one_zero():
    @dataclass(frozen=True)
    class Empty:
        pass

    assert list(Strategy("e", _dummy, Empty, "").params_array(Empty())) == [0.0]


def test_param_index_is_declaration_order():
    assert param_index(_Params) == {"mode": 0, "gain": 1, "on": 2, "count": 3, "limit": 4}


def test_initial_memory_is_zero_and_holds_lambda_and_sign():
    mem = Strategy("dummy", _dummy, _Params, "doc").initial_memory()
    assert mem.shape == (N_MEM,) and not mem.any()
    assert {MEM_LAMBDA, MEM_SIGN} == {0, 1}
