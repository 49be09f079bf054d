"""``rig devices --check``: the rig file against a fake cDAQ chassis (read through the real
nidaqmx Device properties) and pyvisa-sim's vibrometer."""

from __future__ import annotations

from pathlib import Path

import pytest

from drivers.inventory import inventory
from rig.commands.devices import report
from rig.files.config import load_rig
from rig.session.devices_check import check_daq
from tests.drivers.fake_daqmx import FakeDevice

SIM = Path(__file__).parent / "data" / "ofv3001.yaml"
NI9234 = {"product_type": "NI 9234", "ai_physical_chans": [f"cDAQ1Mod1/ai{i}" for i in range(4)],
          "ai_meas_types": [], "ai_current_int_excit_discrete_vals": [0.002],
          "ai_min_rate": 1652.0, "ai_max_single_chan_rate": 51200.0,
          "ai_voltage_rngs": [-5.0, 5.0]}
NI9263 = {"product_type": "NI 9263", "ao_physical_chans": [f"cDAQ1Mod2/ao{i}" for i in range(4)],
          "ao_max_rate": 100000.0, "ao_voltage_rngs": [-10.0, 10.0]}


def hardware(**changes):
    from nidaqmx.constants import UsageTypeAI

    mod1 = {**NI9234, "ai_meas_types": [UsageTypeAI.VOLTAGE,
                                        UsageTypeAI.ACCELERATION_ACCELEROMETER_CURRENT_INPUT]}
    mod1.update(changes)
    return {"cDAQ1": {"product_type": "cDAQ-9174",
                      "chassis_module_devices": ["cDAQ1Mod1", "cDAQ1Mod2"]},
            "cDAQ1Mod1": mod1, "cDAQ1Mod2": NI9263}


def findings(**changes):
    rig, _ = load_rig()
    dev = FakeDevice(hardware=hardware(**changes))
    return {f.what: f for f in check_daq(rig, inventory("cDAQ1", dev.namespace()))}


def test_the_papers_rig_matches_its_chassis():
    f = findings()
    assert all(x.ok for x in f.values()), [x for x in f.values() if not x.ok]
    assert f["DAQ device cDAQ1"].found == "cDAQ-9174"
    assert "IEPE, 2 mA" in f["IEPE on cDAQ1Mod1"].found


def test_a_module_without_iepe_and_a_missing_channel_are_named():
    from nidaqmx.constants import UsageTypeAI

    f = findings(product_type="NI 9215", ai_meas_types=[UsageTypeAI.VOLTAGE],
                 ai_physical_chans=["cDAQ1Mod1/ai0", "cDAQ1Mod1/ai1"])
    assert not f["IEPE on cDAQ1Mod1"].ok
    assert not f["displacement input cDAQ1Mod1/ai2"].ok
    assert not f["cDAQ1Mod1/ai0 module type"].ok
    assert f["cDAQ1Mod1/ai0 module type"].found == "NI 9215"


def test_a_rate_the_module_cannot_do():
    f = findings(ai_max_single_chan_rate=2000.0)
    assert not f["cDAQ1Mod1 sample rate"].ok


def test_no_device_says_what_is_there():
    rig, _ = load_rig()
    dev = FakeDevice(hardware={"Dev1": {"product_type": "USB-6211"}})
    [f] = check_daq(rig, inventory("cDAQ1", dev.namespace()))
    assert not f.ok and "Dev1" in f.found


def test_a_misspelt_device_property_fails_as_it_would_on_hardware():
    dev = FakeDevice(hardware=hardware())
    d = dev.namespace().system.System.local().devices[0]
    assert d.product_type == "cDAQ-9174"
    with pytest.raises(AttributeError, match="product_typ"):
        d.product_typ  # noqa: B018 - the deliberate mistake


def test_the_report_with_the_vibrometer(capsys):
    pyvisa = pytest.importorskip("pyvisa")
    rig, _ = load_rig()
    rig = rig.model_copy(update={"vibrometer": rig.vibrometer.model_copy(
        update={"resource": "ASRL1::INSTR"})})
    rm = pyvisa.ResourceManager(f"{SIM}@sim")
    code = report(rig, daqmx=FakeDevice(hardware=hardware()).namespace(), resource_manager=rm)
    out = capsys.readouterr().out
    assert "vibrometer at ASRL1::INSTR" in out and "signal level" in out
    assert "differs: rig run sets it" in out  # the sim's range is 125 mm/s/V, the file's 1000
    assert code == 0, out
    code = report(rig, daqmx=FakeDevice(driver_present=False).namespace(), vibrometer=False)
    assert code == 1
    assert "NI-DAQmx cannot list devices" in capsys.readouterr().out
