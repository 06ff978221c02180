"""Every registered device passes the conformance check; broken ones are caught."""

from __future__ import annotations

import math

import pytest

from devices.base import Effector, Sensor
from devices.catalog import load_all
from devices.conformance import ConformanceError, check_device
from schemas.devices import SignalSpec
from tests.unit.devices.raw_samples import SAMPLE_RAW

REGISTRY = load_all()


@pytest.mark.parametrize("device_id", REGISTRY.ids())
def test_registered_device_conforms(device_id):
    check_device(REGISTRY.create(device_id), SAMPLE_RAW)


class Liar(Sensor):
    id = "liar"
    signals = (SignalSpec(name="a", min=0.0, max=1.0),)

    def read(self, raw):
        return {"a": 2.0}


class Missing(Liar):
    def read(self, raw):
        return {"b": 0.5}


class NotFinite(Liar):
    def read(self, raw):
        return {"a": math.nan}


class NoClamp(Effector):
    id = "noclamp"
    action_min, action_max, safe_default = 0.0, 1.0, 0.0

    def apply(self, value):
        return value


@pytest.mark.parametrize(
    "device", [Liar(), Missing(), NotFinite(), NoClamp()], ids=lambda d: type(d).__name__
)
def test_broken_device_fails(device):
    with pytest.raises(ConformanceError):
        check_device(device, {None: None})
