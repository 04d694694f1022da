"""Round trip of state-space models through .npz files, atomic writes and clear errors."""

import json
import zipfile

import control as ct
import numpy as np
import pytest

from aeroservo.errors import CaseError
from aeroservo.lti.statespace_io import FORMAT_NAME, load_statespace, save_statespace


def labelled_system(dt):
    rng = np.random.default_rng(0)
    return ct.ss(
        rng.standard_normal((4, 4)),
        rng.standard_normal((4, 2)),
        rng.standard_normal((3, 4)),
        rng.standard_normal((3, 2)),
        dt,
        inputs=["aileron_deflection_rad", "gust_velocity_m_s"],
        outputs=["tip_z_m", "tip_twist_rad", "CL"],
        states=["B1", "C1", "B1dot", "C1dot"],
        name="wing_100mps",
    )


@pytest.mark.parametrize("dt", [0.0025, 0, True])
def test_round_trip_is_exact(tmp_path, dt):
    sys = labelled_system(dt)
    metadata = {
        "speed_m_s": 100.0,
        "operating_point": {"q": np.array([0.1, -0.02]), "alpha_rad": np.float64(0.05)},
        "case_toml": 'name = "luton1991"\n[geometry]\nsemispan_m = 10.0\n',
        "n_modes": 7,
    }
    path = save_statespace(tmp_path / "model.npz", sys, metadata)
    loaded = load_statespace(path)
    for name in ("A", "B", "C", "D"):
        np.testing.assert_array_equal(getattr(loaded.system, name), getattr(sys, name))  # bitwise
    assert loaded.system.dt == sys.dt and type(loaded.system.dt) is type(sys.dt)
    assert list(loaded.system.input_labels) == list(sys.input_labels)
    assert list(loaded.system.output_labels) == list(sys.output_labels)
    assert list(loaded.system.state_labels) == list(sys.state_labels)
    assert loaded.system.name == "wing_100mps"
    assert loaded.metadata["operating_point"]["q"] == [0.1, -0.02]
    assert loaded.metadata["case_toml"] == metadata["case_toml"]
    assert loaded.saved_with["format"] == FORMAT_NAME
    assert "control" in loaded.saved_with
    assert not list(tmp_path.glob("*.tmp"))


def test_overwrite_replaces_atomically(tmp_path):
    path = tmp_path / "model.npz"
    save_statespace(path, labelled_system(0.01), {"version": 1})
    save_statespace(path, labelled_system(0.02), {"version": 2})
    loaded = load_statespace(path)
    assert loaded.metadata == {"version": 2} and loaded.system.dt == 0.02
    assert sorted(p.name for p in tmp_path.iterdir()) == ["model.npz"]


def test_wrong_files_raise_case_error(tmp_path):
    with pytest.raises(CaseError, match="does not exist"):
        load_statespace(tmp_path / "absent.npz")
    text = tmp_path / "notes.npz"
    text.write_text("not a zip archive")
    with pytest.raises(CaseError, match="not a state-space file"):
        load_statespace(text)
    other = tmp_path / "other.npz"
    np.savez(other, A=np.eye(2))
    with pytest.raises(CaseError, match="format tag"):
        load_statespace(other)
    with pytest.raises(CaseError, match="metadata"):
        save_statespace(tmp_path / "m.npz", labelled_system(0.1), {"bad": object()})
    with pytest.raises(CaseError, match="StateSpace"):
        save_statespace(tmp_path / "m.npz", ct.tf([1], [1, 1]))
    with pytest.raises(CaseError, match="folder"):
        save_statespace(tmp_path / "nowhere" / "m.npz", labelled_system(0.1))


def test_file_is_readable_without_pickle(tmp_path):
    path = save_statespace(tmp_path / "model.npz", labelled_system(0.01), {"a": [1, 2]})
    with zipfile.ZipFile(path) as archive:
        assert "metadata_json.npy" in archive.namelist()
    with np.load(path, allow_pickle=False) as data:
        assert json.loads(str(data["metadata_json"])) == {"a": [1, 2]}


def test_files_with_pre_vocabulary_signal_names_load_with_the_current_names(tmp_path):
    old = ct.ss(
        [[0.5]],
        [[1.0, 0.0]],
        [[1.0], [2.0]],
        [[0.0, 0.0], [0.0, 0.0]],
        0.01,
        inputs=["beta_rad", "gust_m_s"],
        outputs=["sensor_bending_velocity_m_s", "CL"],
        states=["actuator_beta_rad"],
    )
    loaded = load_statespace(save_statespace(tmp_path / "old.npz", old, {})).system
    assert list(loaded.input_labels) == ["aileron_deflection_rad", "gust_velocity_m_s"]
    assert list(loaded.output_labels) == ["bending_velocity_m_s", "CL"]
    assert list(loaded.state_labels) == ["actuator_deflection_rad"]
