"""CANReceiver: the device side counts lost frames, bad checksums and undecodable frames."""

import can

from skprospective.deploy import CANExporter, CANReceiver


def test_receiver_detects_lost_frames_and_bad_checksums(channel):
    with CANReceiver(channel=channel) as rx, can.Bus(channel=channel, interface="virtual") as raw:
        tx = CANExporter(bus=raw)
        for counter in (0, 1, 4):  # frames 2 and 3 never sent
            raw.send(can.Message(arbitration_id=0x200, is_extended_id=False,
                                 data=tx.codec.encode([1.0, 2.0], counter)))
        corrupt = bytearray(tx.codec.encode([1.0, 2.0], 5))
        corrupt[0] ^= 1
        raw.send(can.Message(arbitration_id=0x200, is_extended_id=False, data=corrupt))
        raw.send(can.Message(arbitration_id=0x123, data=b"\x00"))  # other traffic is ignored
        raw.send(can.Message(arbitration_id=0x200, is_extended_id=False, data=b"\x00"))
        frames = rx.receive_all(timeout=0.1)
        tx.close()
    assert [f.counter_ok for f in frames] == [True, True, False, True]
    assert [f.checksum_ok for f in frames] == [True, True, True, False]
    assert rx.report() == {"frames": 4, "checksum_errors": 1, "counter_gaps": 1,
                           "lost_frames": 2, "decode_errors": 1}
