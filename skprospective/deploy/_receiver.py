"""CAN receiver: the device side of the link, decoding and verifying joint commands."""

import time
from dataclasses import dataclass

import can
import numpy as np

from ._codec import JointCommandCodec


@dataclass(frozen=True)
class ReceivedCommand:
    """A joint-command frame as the device sees it (the fields are also its attributes).

    Parameters
    ----------
    values : ndarray of shape (n_signals,)
        Decoded joint angles.
    counter : int
    checksum_ok : bool
        The CRC matches the payload.
    counter_ok : bool
        The counter is the previous one + 1 (always true for the first frame).
    timestamp : float
        Bus timestamp of the frame.
    joint_valid : ndarray of shape (n_signals,), dtype=bool
        Per signal, whether the sender flagged it as commanded (its DBC valid
        flag is 1; True for a signal without a flag). A device acts on a joint
        only if the frame is :attr:`valid` and the joint's flag is set.
    mode : int or None, default=None
        Index of the task head in command (None: the frame names none).
    confidence : float or None, default=None
        The mode recogniser's probability of ``mode`` (None: set by hand, or no mode).
    mode_label : object, default=None
        ``modes[mode]`` when the receiver was given the model's task labels.
    """

    values: np.ndarray
    counter: int
    checksum_ok: bool
    counter_ok: bool
    timestamp: float
    joint_valid: np.ndarray
    mode: int | None = None
    confidence: float | None = None
    mode_label: object = None

    @property
    def valid(self):
        """Whether a device should act on this frame (checksum and counter both fine)."""
        return self.checksum_ok and self.counter_ok


class CANReceiver:
    """Receive and verify joint commands: decode, check CRC, track the rolling counter.

    Meant for tests, for monitoring a live bus, and as a reference for
    firmware: a device should act only on frames whose checksum matches
    and whose counter follows the previous one.

    Parameters
    ----------
    dbc, message, signals
        As for :class:`CANExporter`; use the same values on both sides.
    channel : str or int, default="skprospective"
    interface : str, default="virtual"
    bus : can.BusABC or None, default=None
        Listen on this bus instead of opening one (not shut down on close).
    counter, checksum
        As for :class:`CANExporter`.
    valid_flags : "auto", dict or None, default="auto"
        As for :class:`JointCommandCodec`.
    modes : sequence or None, default=None
        The model's task labels in order (an artifact's ``metadata["tasks"]``): each
        frame's ``mode_label`` is then the label of its ``ActiveMode``.
    **bus_kwargs
        Extra keyword arguments for :class:`can.Bus`.

    Examples
    --------
    See :class:`CANExporter`.
    """

    def __init__(self, dbc=None, message="JointPositionCommand", signals=None, *,
                 channel="skprospective", interface="virtual", bus=None, counter="Counter",
                 checksum="Checksum", valid_flags="auto", modes=None, **bus_kwargs):
        self.codec = JointCommandCodec(dbc, message, signals, counter=counter, checksum=checksum,
                                       valid_flags=valid_flags)
        msg = self.codec.message
        mask = 0x1FFFFFFF if msg.is_extended_frame else 0x7FF
        self._owns_bus = bus is None
        self.bus = can.Bus(channel=channel, interface=interface, **bus_kwargs) if bus is None else bus
        self.bus.set_filters([{"can_id": msg.frame_id, "can_mask": mask,
                               "extended": msg.is_extended_frame}])
        self.modes = None if modes is None else list(modes)
        self._previous = None
        self.frames = 0
        self.checksum_errors = 0
        self.counter_gaps = 0
        self.lost_frames = 0
        self.decode_errors = 0

    def recv(self, timeout=0.0):
        """Next joint-command frame, or ``None`` if none arrives within ``timeout`` seconds.

        Parameters
        ----------
        timeout : float, default=0.0
            Seconds to wait (0: only a frame already received).

        Returns
        -------
        frame : ReceivedCommand or None
        """
        deadline = time.monotonic() + timeout
        while True:
            msg = self.bus.recv(timeout=max(0.0, deadline - time.monotonic()))
            if msg is None:
                return None
            if msg.arbitration_id != self.codec.message.frame_id or msg.is_error_frame:
                continue
            try:
                decoded = self.codec.decode(msg.data)
            except Exception:  # a malformed frame is counted, never fatal
                self.decode_errors += 1
                continue
            return self._verify(decoded, msg.timestamp)

    def _verify(self, decoded, timestamp):
        self.frames += 1
        if not decoded.checksum_ok:
            self.checksum_errors += 1
        counter_ok = True
        if self._previous is not None:
            expected = (self._previous + 1) % self.codec.counter_modulo
            if decoded.counter != expected:
                counter_ok = False
                self.counter_gaps += 1
                self.lost_frames += (decoded.counter - expected) % self.codec.counter_modulo
        self._previous = decoded.counter
        label = None
        if self.modes is not None and decoded.mode is not None and decoded.mode < len(self.modes):
            label = self.modes[decoded.mode]
        return ReceivedCommand(decoded.values, decoded.counter, decoded.checksum_ok,
                               counter_ok, timestamp, decoded.joint_valid, decoded.mode,
                               decoded.confidence, label)

    def receive_all(self, timeout=0.1):
        """Every frame until none arrives for ``timeout`` seconds.

        Parameters
        ----------
        timeout : float, default=0.1
            Seconds of silence that end the drain.

        Returns
        -------
        frames : list of ReceivedCommand
        """
        frames = []
        while (frame := self.recv(timeout)) is not None:
            frames.append(frame)
        return frames

    def report(self):
        """The receiver's counters.

        Returns
        -------
        report : dict
            ``frames``, ``checksum_errors``, ``counter_gaps``, ``lost_frames`` and
            ``decode_errors``.
        """
        return {"frames": self.frames, "checksum_errors": self.checksum_errors,
                "counter_gaps": self.counter_gaps, "lost_frames": self.lost_frames,
                "decode_errors": self.decode_errors}

    def close(self):
        """Shut the bus down if the receiver opened it."""
        if self._owns_bus:
            self.bus.shutdown()
            self._owns_bus = False

    def __enter__(self):
        return self

    def __exit__(self, *exc_info):
        self.close()
