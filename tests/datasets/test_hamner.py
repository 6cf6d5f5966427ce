"""Hamner & Delp (2013) running speeds: the real files against their SOURCE.md table."""

import numpy as np
import pytest

from skprospective.datasets import load_hamner_running, read_opensim_storage, residual_limb

HAMNER = "hamner2013-running-speeds"
# Rows per subject and speed, from SOURCE.md (subject02 at 120 Hz).
ROWS = {
    "subject01": (547, 475, 510, 393), "subject02": (684, 601, 492, 450),
    "subject03": (572, 561, 540, 364), "subject04": (606, 582, 592, 539),
    "subject08": (495, 529, 541, 516), "subject10": (542, 583, 543, 544),
    "subject11": (514, 527, 545, 499),
}
TASKS = ["run_2.0", "run_3.0", "run_4.0", "run_5.0"]


@pytest.fixture(scope="module")
def hamner_dir(shared_datasets):
    return shared_datasets / HAMNER


@pytest.fixture(scope="module")
def running(hamner_dir):
    return load_hamner_running(hamner_dir)


def test_every_trial_and_subject_is_loaded(running):
    assert running.task_names == TASKS
    assert sorted(set(running.subject)) == sorted(ROWS)
    assert running.sampling_rate == 100.0
    for subject, counts in ROWS.items():
        for task, rows in zip(TASKS, counts):
            n = int(((running.subject == subject) & (running.task == task)).sum())
            # subject02 is resampled from 120 to 100 Hz: 5/6 of its rows, rounded up.
            expected = int(np.ceil(rows * 5 / 6)) if subject == "subject02" else rows
            assert n == expected, (subject, task)
    assert len(set(running.sequence)) == 28


def test_columns_are_joint_coordinates_without_locked_ones_or_markers(running):
    assert running.data.shape[1] == 28  # 37 coordinates - 8 locked - the target
    assert not [c for c in running.feature_names if c.startswith(("subtalar", "mtp", "wrist"))]
    assert "knee_angle_l" in running.feature_names and "pelvis_tx" in running.feature_names
    assert not running.data.isna().any().any()


def test_knee_flexion_is_made_positive(hamner_dir, running):
    raw = read_opensim_storage(hamner_dir / "subject01_Run_2.mot")
    rows = running.sequence == "subject01_Run_2"
    np.testing.assert_allclose(running.target[rows].to_numpy(), -raw["knee_angle_r"].to_numpy())
    # SOURCE.md: right knee flexion -147...-2 deg in the files, so 2...147 deg here.
    assert 1.5 < running.target.min() < 2.5 and 145 < running.target.max() < 148
    flipped = load_hamner_running(hamner_dir, subjects=["subject01"], knee_flexion_positive=False)
    assert flipped.target.max() < 0


def test_resampled_subject_keeps_its_waveform(hamner_dir):
    native = load_hamner_running(hamner_dir, subjects=["subject02"], resample_to=None)
    assert native.sampling_rate == 120.0
    resampled = load_hamner_running(hamner_dir, subjects=["subject02"])
    for trial in sorted(set(native.sequence)):
        a = native.target[native.sequence == trial].to_numpy()
        b = resampled.target[resampled.sequence == trial].to_numpy()
        t_native = np.arange(len(a)) / 120.0
        t_resampled = np.arange(len(b)) / 100.0
        inside = (t_resampled > 0.1) & (t_resampled < t_native[-1] - 0.1)  # filter edges
        interpolated = np.interp(t_resampled[inside], t_native, a)
        assert np.max(np.abs(b[inside] - interpolated)) < 1.0, trial  # degrees


def test_mixed_rates_without_resampling_are_refused(hamner_dir):
    with pytest.raises(ValueError, match="one known sampling rate"):
        load_hamner_running(hamner_dir, resample_to=None)


def test_subject_and_task_selection(hamner_dir):
    two = load_hamner_running(hamner_dir, subjects=["subject03", "subject11"],
                              tasks={"run_2.0": "slow", "run_5.0": "fast"})
    assert two.task_names == ["slow", "fast"]
    assert sorted(set(two.subject)) == ["subject03", "subject11"]


def test_empty_folder_is_a_clear_error(tmp_path):
    with pytest.raises(ValueError, match="no Hamner running file"):
        load_hamner_running(tmp_path)


def test_feeds_residual_limb_with_device_sensors(running):
    knee = residual_limb(running, target="knee_angle_r", level="transfemoral",
                         device_sensors=True, sensors="onboard")
    assert knee.feature_names == ["socket_thigh_angle_r", "socket_thigh_angle_r_vel",
                                  "encoder_knee_angle_r", "device_shank_angle_r",
                                  "device_shank_angle_r_vel"]
    assert np.isfinite(knee.data.to_numpy()).all()
