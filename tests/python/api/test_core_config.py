"""HandConfig: thesis defaults, TOML loading and round trip, pickling, and validation errors
that name the file and the field."""

from __future__ import annotations

import math
import pickle
from pathlib import Path

import pytest

import qddhand as qh

EXAMPLE = Path(__file__).resolve().parents[3] / "examples" / "my_hand.toml"


def test_thesis_defaults() -> None:
    cfg = qh.HandConfig.thesis()
    assert isinstance(cfg, qh.HandConfig)
    assert cfg.transmission.n1 == 2.57 and cfg.transmission.n2 == 1.0
    assert cfg.motor.kv == 360 and cfg.motor.pole_pairs == 7
    assert cfg.encoder.counts_per_rev == 16384
    assert cfg.driver.bus_voltage == 12
    assert (cfg.finger.l1, cfg.finger.l2) == (0.055, 0.045)
    assert (cfg.finger.theta1_min, cfg.finger.theta1_max) == (0.0, 3.0)
    assert cfg.finger.theta2_min == pytest.approx(-math.pi / 2)
    assert cfg.finger.theta2_max == pytest.approx(3 * math.pi / 4)
    assert cfg.control.impedance_rate * cfg.control.foc_ratio == 5000
    # kt = 60 / (2 pi KV) (docs/hand.md section 5)
    assert cfg.torque_constant == pytest.approx(60 / (2 * math.pi * 360), rel=1e-12)
    cfg.validate()


def test_field_table_matches_sections() -> None:
    names = [n for n, _, _ in qh.HandConfig.fields()]
    assert len(names) == len(set(names))
    assert {n.split(".")[0] for n in names} == set(qh.HandConfig.sections())
    # each once, in the order the table first names it (it once listed hand, motor and
    # contact twice: the table is not grouped by section)
    assert qh.HandConfig.sections() == list(dict.fromkeys(n.split(".")[0] for n in names))
    for name, unit, rule in qh.HandConfig.fields():
        assert rule in {"finite", "non_negative", "positive", "count", "switch"}
        assert isinstance(unit, str)
        section, key = name.split(".")
        assert getattr(getattr(qh.HandConfig(), section), key) == qh.HandConfig().get(name)


def test_example_file_loads() -> None:
    cfg = qh.HandConfig.from_toml(EXAMPLE)
    assert cfg.finger.l1 == 0.060 and cfg.finger.l2 == 0.048
    assert cfg.hand.base_spacing == 0.085
    assert cfg.motor.max_current == 6.0 and cfg.motor.max_temperature == 70
    assert cfg.control.id_control == 1.0 and cfg.control.special_case == 1.0
    assert cfg.motor.phase_resistance == qh.HandConfig.thesis().motor.phase_resistance  # default kept


def test_toml_round_trip(tmp_path: Path) -> None:
    cfg = qh.HandConfig.thesis()
    cfg.motor.kv = 420.0
    cfg.finger.l2 = 0.0475
    cfg.control.id_control = 0
    cfg.motor.phase_inductance = 6.5e-5
    path = tmp_path / "hand.toml"
    path.write_text(cfg.to_toml())
    back = qh.HandConfig.from_toml(path)
    assert back == cfg
    assert back.to_dict() == cfg.to_dict()
    assert qh.HandConfig.from_dict(cfg.to_dict()) == cfg


def test_pickle_and_copy_keep_values_and_class() -> None:
    cfg = qh.HandConfig.thesis()
    cfg.motor.kv = 400.0
    for other in (pickle.loads(pickle.dumps(cfg)), cfg.copy()):
        assert isinstance(other, qh.HandConfig)
        assert other == cfg
    c2 = cfg.copy()
    c2.motor.kv = 100.0
    assert cfg.motor.kv == 400.0  # independent


def _write(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "bad.toml"
    path.write_text(text)
    return path


@pytest.mark.parametrize(
    "text, field",
    [
        ("[motor]\nkv = nan\n", "motor.kv"),
        ("[motor]\nkv = inf\n", "motor.kv"),
        ("[motor]\nkv = -360\n", "motor.kv"),
        ("[control]\ncurrent_kp = -0.1\n", "control.current_kp"),
        ("[control]\ncurrent_ki = nan\n", "control.current_ki"),
        ("[control]\nsafe_damping = -inf\n", "control.safe_damping"),
        ("[control]\nfoc_ratio = 2.5\n", "control.foc_ratio"),
        ("[control]\nid_control = 2\n", "control.id_control"),
        ("[finger]\nl1 = [0.05, 0.06]\n", "finger.l1"),
        ("[finger]\nl1 = \"55 mm\"\n", "finger.l1"),
        ("[motor]\nkv = true\n", "motor.kv"),
        ("[finger]\ntheta1_min = 3.5\n", "finger.theta1_max"),
        ("[motor]\nmax_temperature = 20\n", "motor.max_temperature"),
        ("[control]\nfoc_ratio = 50\n", "control.impedance_rate"),
    ],
)
def test_bad_values_name_file_and_field(tmp_path: Path, text: str, field: str) -> None:
    path = _write(tmp_path, text)
    with pytest.raises(ValueError) as err:
        qh.HandConfig.from_toml(path)
    assert str(path) in str(err.value)
    assert field in str(err.value)


def test_unknown_keys_and_sections_are_refused(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match=r"unknown key 'motor\.kvv'.*'kv'"):
        qh.HandConfig.from_toml(_write(tmp_path, "[motor]\nkvv = 360\n"))
    with pytest.raises(ValueError, match=r"unknown section \[motr\]"):
        qh.HandConfig.from_toml(_write(tmp_path, "[motr]\nkv = 360\n"))
    with pytest.raises(ValueError, match=r"\[motor\] must be a table"):
        qh.HandConfig.from_dict({"motor": 360})
    with pytest.raises(TypeError, match="expected a table"):
        qh.HandConfig.from_dict([("motor", {})])  # type: ignore[arg-type]


def test_attribute_writes_are_validated_and_not_applied() -> None:
    cfg = qh.HandConfig.thesis()
    with pytest.raises(ValueError, match=r"motor\.phase_inductance must be finite and > 0 \(got -1e-09\)"):
        cfg.motor.phase_inductance = -1e-9
    assert cfg.motor.phase_inductance == 80e-6
    with pytest.raises(ValueError, match=r"finger\.l1"):
        cfg.set("finger.l1", float("nan"))
    with pytest.raises(TypeError, match=r"finger\.l1: expected a number"):
        cfg.finger.l1 = [0.05, 0.06]
    with pytest.raises(AttributeError, match=r"motor\.kvv"):
        _ = cfg.motor.kvv
    with pytest.raises(KeyError, match=r"motor\.nope"):
        cfg.get("motor.nope")
    assert cfg == qh.HandConfig.thesis()


def test_relations_checked_by_validate() -> None:
    cfg = qh.HandConfig.thesis()
    cfg.finger.theta2_min = 3.0  # each value is finite, the pair is not a range
    with pytest.raises(ValueError, match=r"finger\.theta2_max must be greater than finger\.theta2_min"):
        cfg.validate()
