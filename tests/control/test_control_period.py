"""One control period: every law and drive is built with the scenario's period (keyword-only, no
default), and a law that declares the periods it is made for refuses any other."""

from __future__ import annotations

import inspect

import pytest
from conftest import make_diffdrive

from formation_mj.control.base import Controller
from formation_mj.control.controllers import all_controllers
from formation_mj.robots.carlike_drive import CarlikeDrive
from formation_mj.robots.drive import Drive

SHIPPED = {n: law for n, law in all_controllers().items() if law.__module__.startswith("formation_mj.control.laws.")}


@pytest.mark.parametrize("cls", [Controller, *sorted(SHIPPED.values(), key=lambda c: c.name), Drive, CarlikeDrive],
                         ids=lambda c: c.__name__)
def test_control_period_is_keyword_only_without_default(cls):
    p = inspect.signature(cls.__init__).parameters["control_period"]
    assert p.kind is inspect.Parameter.KEYWORD_ONLY
    assert p.default is inspect.Parameter.empty


def test_a_law_built_without_a_period_is_refused():
    """The laws that used to default to 1 ms or 20 ms cannot silently run at a period of their own."""
    for name in ("sole_smc", "ndob_smc", "defoort_2smc", "hgo_nn_backstepping", "shojaei_nn_of"):
        with pytest.raises(TypeError, match="control_period"):
            SHIPPED[name](make_diffdrive("f"))
    law = SHIPPED["sole_smc"](make_diffdrive("f"), control_period=0.004)
    assert law.control_period == 0.004


class _OneKilohertz(Controller):
    name = "test_one_kilohertz"
    role = "follower"
    control_period_range_s = (1e-3, 1e-3)


def test_a_law_refuses_a_period_outside_its_declared_range():
    assert _OneKilohertz(make_diffdrive("f"), control_period=1e-3).control_period == 1e-3
    with pytest.raises(ValueError, match=r"robot 'f': law 'test_one_kilohertz' needs a control period of 0\.001 s, "
                                         r"not 0\.01 s"):
        _OneKilohertz(make_diffdrive("f"), control_period=0.01)
    assert Controller.period_unsupported("f", 123.0) is None  # no declaration: any period
