import can
import numpy as np
import pytest

from skprospective.deploy import CANExporter, CANReceiver


@pytest.mark.parametrize("suffix", [".blf", ".asc"])
def test_frames_reach_a_receiver_and_the_log(channel, tmp_path, suffix):
    log = tmp_path / f"frames{suffix}"
    commands = np.c_[np.linspace(-30, 90, 300), np.linspace(20, -20, 300)]
    with CANReceiver(channel=channel) as rx:
        with CANExporter(channel=channel, log_file=log) as tx:
            assert all(tx.send(c) for c in commands)
            assert tx.report().frames_sent == 300
        frames = rx.receive_all(timeout=0.2)
    assert len(frames) == 300
    np.testing.assert_allclose([f.values for f in frames], commands, atol=0.005 + 1e-9)
    assert [f.counter for f in frames] == [k % 256 for k in range(300)]  # wraps 255 -> 0
    assert all(f.valid for f in frames)
    assert rx.report()["counter_gaps"] == 0 and rx.report()["checksum_errors"] == 0
    logged = list(can.LogReader(log))
    assert len(logged) == 300
    assert [bytes(m.data) for m in logged][:3] == [tx.codec.encode(c, k)
                                                  for k, c in enumerate(commands[:3])]


def test_a_device_reading_both_joints_sees_an_ankle_only_controller_as_such(channel):
    with CANReceiver(channel=channel) as device:  # reads knee and ankle
        with CANExporter(signals=["AnkleAngle"], channel=channel) as tx:
            assert tx.send([-4.5])
        (frame,) = device.receive_all(timeout=0.2)
    assert frame.valid
    np.testing.assert_allclose(frame.values, [0.0, -4.5])
    # KneeAngle is 0 on the wire, but flagged as not commanded: the device must not act on it
    assert frame.joint_valid.tolist() == [False, True]


def test_bus_errors_and_timeouts_are_counted_not_raised(channel, flaky_bus, tmp_path):
    log = tmp_path / "frames.blf"
    bus = flaky_bus(channel, {2: can.CanOperationError, 5: can.CanTimeoutError,
                              6: can.CanTimeoutError, 8: OSError})
    with CANReceiver(channel=channel) as rx:
        with CANExporter(bus=bus, log_file=log) as tx:
            sent = [tx.send([float(k), 0.0]) for k in range(12)]
            report = tx.report()
        frames = rx.receive_all(timeout=0.2)
    assert sent.count(False) == 4
    assert report.frames_sent == 8
    assert report.bus_errors == 2 and report.send_timeouts == 2
    assert "injected fault on send #8" in report.last_error
    # Only frames that went out advance the counter, so the receiver sees no gap.
    assert [f.counter for f in frames] == list(range(8))
    assert [f.values[0] for f in frames] == [0, 1, 3, 4, 7, 9, 10, 11]
    assert rx.report()["counter_gaps"] == 0
    assert len(list(can.LogReader(log))) == 8
    assert bus.calls == 12  # an exporter handed a bus leaves it open for its owner
    bus.send(can.Message(arbitration_id=1))


def test_out_of_range_value_raises_instead_of_being_hidden(channel):
    import cantools

    with CANExporter(channel=channel) as tx:
        with pytest.raises(cantools.database.EncodeError):
            tx.send([200.0, 0.0])
        assert tx.report().frames_sent == 0


def test_send_after_close_is_a_counted_bus_error(channel):
    tx = CANExporter(channel=channel)
    tx.close()
    tx.close()  # idempotent
    assert tx.send([0.0, 0.0]) is False
    assert tx.report().bus_errors == 1
