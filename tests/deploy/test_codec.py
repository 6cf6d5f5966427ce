import cantools
import numpy as np
import pytest

from skprospective.deploy import DEFAULT_DBC, JointCommandCodec, crc8_sae_j1850


def test_default_dbc_is_shipped_and_describes_the_command():
    assert DEFAULT_DBC.is_file()
    msg = cantools.database.load_file(str(DEFAULT_DBC)).get_message_by_name(
        "JointPositionCommand")
    angles = {s.name: s for s in msg.signals if s.name.endswith("Angle")}
    assert set(angles) == {"KneeAngle", "AnkleAngle"}
    for sig in angles.values():
        assert sig.length == 16 and sig.is_signed and sig.scale == 0.01
    assert {s.name for s in msg.signals} >= {"Counter", "Checksum"}


def test_crc_check_value():
    assert crc8_sae_j1850(b"123456789") == 0x4B
    assert crc8_sae_j1850(b"") == 0x00


def test_round_trip_to_resolution_with_counter_and_checksum():
    codec = JointCommandCodec()
    assert codec.signals == ("KneeAngle", "AnkleAngle")
    assert codec.counter_modulo == 256
    for values in ([0.0, 0.0], [-180.0, 180.0], [12.345678, -7.891], [179.994, -179.996]):
        data = codec.encode(values, counter=300)
        assert len(data) == 8
        decoded = codec.decode(data)
        np.testing.assert_allclose(decoded.values, values, atol=0.005 + 1e-9)
        assert decoded.counter == 300 % 256
        assert decoded.checksum_ok
        # The receiver can recompute the documented CRC from bytes 0-6 itself.
        assert data[7] == crc8_sae_j1850(data[:7])


def test_corrupted_frame_fails_the_checksum():
    codec = JointCommandCodec()
    data = bytearray(codec.encode([10.0, -5.0], counter=1))
    for i in range(7):
        bad = bytearray(data)
        bad[i] ^= 0x04
        assert not codec.decode(bytes(bad)).checksum_ok


def test_strict_range_checking_stays_on():
    codec = JointCommandCodec(signals=["AnkleAngle"])
    with pytest.raises(cantools.database.EncodeError):
        codec.encode([180.01])
    with pytest.raises(cantools.database.EncodeError):
        codec.encode([np.nan])


def test_unused_signals_are_sent_as_zero_or_constants():
    codec = JointCommandCodec(signals=["AnkleAngle"])
    assert codec.decode(codec.encode([3.0])).signals["KneeAngle"] == 0
    codec = JointCommandCodec(signals=["AnkleAngle"], constants={"KneeAngle": 12.5})
    decoded = codec.decode(codec.encode([3.0]))
    assert decoded.signals["KneeAngle"] == 12.5
    assert decoded.signals["KneeValid"] == 0  # a constant is not a command


def test_default_dbc_has_a_one_bit_valid_flag_per_joint():
    msg = cantools.database.load_file(str(DEFAULT_DBC)).get_message_by_name(
        "JointPositionCommand")
    flags = {s.name: s for s in msg.signals if s.name.endswith("Valid")}
    assert set(flags) == {"KneeValid", "AnkleValid", "ModeValid"}  # ModeValid: the mode's
    assert all(f.length == 1 and not f.is_signed for f in flags.values())
    assert JointCommandCodec().valid_flags == {"KneeAngle": "KneeValid",
                                               "AnkleAngle": "AnkleValid"}


@pytest.mark.parametrize("sent", [["KneeAngle", "AnkleAngle"], ["KneeAngle"], ["AnkleAngle"]])
def test_valid_flags_say_which_joints_are_commanded(sent):
    data = JointCommandCodec(signals=sent).encode(np.zeros(len(sent)), counter=3)
    device = JointCommandCodec()  # the device reads both joints
    decoded = device.decode(data)
    assert decoded.checksum_ok
    expected = [name in sent for name in device.signals]
    np.testing.assert_array_equal(decoded.joint_valid, expected)
    assert [decoded.signals[f"{n[:-5]}Valid"] for n in device.signals] == [int(e) for e in expected]


def test_documented_example_frame():
    # docs/deployment.md: knee 12.34 deg, ankle -5.00 deg, counter 7
    assert JointCommandCodec().encode([12.34, -5.0], counter=7).hex(" ") == \
        "d2 04 0c fe 03 00 07 55"


def test_valid_flags_can_be_turned_off_or_named():
    codec = JointCommandCodec(signals=["AnkleAngle"], valid_flags=None)
    decoded = codec.decode(codec.encode([1.0]))
    assert codec.valid_flags == {} and decoded.joint_valid.tolist() == [True]
    assert decoded.signals["AnkleValid"] == 0  # an unmapped flag is left at 0
    codec = JointCommandCodec(signals=["AnkleAngle"], valid_flags={"AnkleAngle": "KneeValid"})
    assert codec.decode(codec.encode([1.0])).signals["KneeValid"] == 1


def test_configuration_errors():
    with pytest.raises(ValueError, match="not in message"):
        JointCommandCodec(signals=["HipAngle"])
    with pytest.raises(ValueError, match="without the counter"):
        JointCommandCodec(signals=["Counter"])
    with pytest.raises(ValueError, match="one unsigned byte"):
        JointCommandCodec(signals=["AnkleAngle"], checksum="KneeAngle")
    with pytest.raises(ValueError, match="Expected 2 value"):
        JointCommandCodec().encode([1.0])
    with pytest.raises(ValueError, match="valid flags"):
        JointCommandCodec(signals=["AnkleAngle", "AnkleValid"])
    with pytest.raises(ValueError, match='"auto", a dict or None'):
        JointCommandCodec(valid_flags="yes")
    with pytest.raises(ValueError, match="not in the message"):
        JointCommandCodec(valid_flags={"AnkleAngle": "AnkleOk"})
    with pytest.raises(ValueError, match="one unsigned bit"):
        JointCommandCodec(signals=["AnkleAngle"], valid_flags={"AnkleAngle": "KneeAngle"})


def test_other_dbc_without_counter_or_checksum(tmp_path):
    dbc = tmp_path / "big_endian.dbc"
    dbc.write_text(
        'VERSION ""\n\nNS_ :\n\nBS_:\n\nBU_: PC\n\n'
        "BO_ 2147484177 Cmd: 4 PC\n"  # extended id 0x211
        ' SG_ Hip : 7|16@0- (0.1,0) [-90|90] "deg" Vector__XXX\n'
        ' SG_ Crc : 23|8@0+ (1,0) [0|255] "" Vector__XXX\n'
    )
    codec = JointCommandCodec(dbc, "Cmd", ["Hip"], counter=None, checksum="Crc")
    assert codec.message.is_extended_frame
    decoded = codec.decode(codec.encode([-12.3]))
    np.testing.assert_allclose(decoded.values, [-12.3], atol=0.05)
    assert decoded.checksum_ok
    plain = JointCommandCodec(dbc, "Cmd", ["Hip"], counter=None, checksum=None)
    assert plain.decode(plain.encode([45.0])).checksum_ok
