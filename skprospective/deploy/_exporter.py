"""CAN exporter: encoded joint commands onto a python-can bus, with optional logging."""

import time
from dataclasses import dataclass

import can

from ._codec import JointCommandCodec


@dataclass(frozen=True)
class ExporterReport:
    """What happened to the frames :class:`CANExporter` tried to send.

    The fields are also its attributes.

    Parameters
    ----------
    frames_sent : int
        Frames accepted by the bus (and logged).
    bus_errors : int
        Sends that failed with a bus error (:class:`can.CanError` or
        :class:`OSError`) other than a timeout.
    send_timeouts : int
        Sends that failed with :class:`can.CanTimeoutError`.
    log_errors : int
        Frames that were sent but could not be written to the log file.
    last_error : str or None
        ``repr`` of the most recent failure.
    """

    frames_sent: int
    bus_errors: int
    send_timeouts: int
    log_errors: int
    last_error: object = None

    def as_dict(self):
        """Plain ``dict`` of every field.

        Returns
        -------
        report : dict
        """
        return dict(self.__dict__)


class CANExporter:
    """Send joint commands as CAN frames, surviving bus errors and timeouts.

    Each :meth:`send` encodes one command with :class:`JointCommandCodec`
    (cantools, strict range checking on), stamps the rolling counter and the
    checksum, and hands the frame to a python-can bus. A failed send is
    counted, remembered and reported, and :meth:`send` returns ``False``;
    it never raises for bus problems, so a control loop keeps its rhythm. The
    counter only advances for frames the bus accepted, so the receiver sees a
    counter gap exactly when a frame that went out was lost.

    Run a :class:`SafetyLimiter` before the exporter: a value outside the DBC
    range is a bug upstream and raises :class:`cantools.database.EncodeError`.

    Parameters
    ----------
    dbc : str, path or None, default=None
        DBC file; ``None`` uses the shipped ``joint_command.dbc``.
    message : str, default="JointPositionCommand"
    signals : sequence of str or None, default=None
        Signal for each command value, in order (see :class:`JointCommandCodec`).
    channel : str or int, default="skprospective"
        python-can channel (``"can0"`` for socketcan on a device).
    interface : str, default="virtual"
        Any python-can interface name, e.g. ``"socketcan"``, ``"pcan"``.
    bus : can.BusABC or None, default=None
        Use this bus instead of opening one from ``interface``/``channel``;
        the exporter then does not shut it down.
    log_file : str, path or None, default=None
        Log every sent frame with :class:`can.Logger`; the suffix picks the
        format (``.blf``, ``.asc``, ``.log``, ``.csv``...).
    send_timeout : float or None, default=0.001
        Seconds :meth:`can.BusABC.send` may block; ``None`` blocks forever
        (not advisable in a control loop).
    counter, checksum, constants, valid_flags
        Passed to :class:`JointCommandCodec` (by default the sent joints'
        valid flags are 1 and every other joint's are 0).
    **bus_kwargs
        Extra keyword arguments for :class:`can.Bus` (e.g. ``bitrate``).

    Attributes
    ----------
    codec : JointCommandCodec
    bus : can.BusABC

    Examples
    --------
    >>> from skprospective.deploy import CANExporter, CANReceiver
    >>> with CANReceiver(signals=["AnkleAngle"], channel="doc") as rx, \\
    ...         CANExporter(signals=["AnkleAngle"], channel="doc") as tx:
    ...     tx.send([5.25])
    ...     frame = rx.recv(timeout=1.0)
    True
    >>> frame.values, frame.counter, frame.checksum_ok
    (array([5.25]), 0, True)
    """

    def __init__(self, dbc=None, message="JointPositionCommand", signals=None, *,
                 channel="skprospective", interface="virtual", bus=None, log_file=None,
                 send_timeout=0.001, counter="Counter", checksum="Checksum", constants=None,
                 valid_flags="auto", **bus_kwargs):
        self.codec = JointCommandCodec(dbc, message, signals, counter=counter,
                                       checksum=checksum, constants=constants,
                                       valid_flags=valid_flags)
        self.send_timeout = send_timeout
        self._owns_bus = bus is None
        self.bus = can.Bus(channel=channel, interface=interface, **bus_kwargs) if bus is None else bus
        self.log_file = log_file
        self._logger = None
        if log_file is not None:
            try:
                self._logger = can.Logger(log_file)
            except BaseException:
                self._shutdown_bus()
                raise
        self._counter = 0
        self._frames_sent = 0
        self._bus_errors = 0
        self._send_timeouts = 0
        self._log_errors = 0
        self._last_error = None
        self._closed = False

    @property
    def counter(self):
        """Counter value the next frame will carry."""
        return self._counter % self.codec.counter_modulo

    def send(self, values, *, mode=None, confidence=None):
        """Encode and send one command.

        Parameters
        ----------
        values : float or array-like of shape (n_signals,)
            Safe (already limited) command per signal.
        mode : int or None, default=None
            Index of the task head in command (``StreamingPredictor.mode_index``).
        confidence : float or None, default=None
            The recogniser's probability of it (``StreamingPredictor.confidence``;
            None when the mode was set by hand). Both are ignored by a DBC without
            mode signals (``JointCommandCodec.has_mode``).

        Returns
        -------
        sent : bool
            ``True`` if the bus accepted the frame, ``False`` after a counted
            bus error or timeout.
        """
        msg = can.Message(
            arbitration_id=self.codec.message.frame_id,
            is_extended_id=self.codec.message.is_extended_frame,
            data=self.codec.encode(values, self.counter, mode=mode, confidence=confidence),
            timestamp=time.time(),
        )
        try:
            self.bus.send(msg, timeout=self.send_timeout)
        except can.CanTimeoutError as exc:  # before OSError: it is a TimeoutError too
            self._send_timeouts += 1
            self._last_error = repr(exc)
            return False
        except (can.CanError, OSError) as exc:
            self._bus_errors += 1
            self._last_error = repr(exc)
            return False
        self._counter = (self._counter + 1) % self.codec.counter_modulo
        self._frames_sent += 1
        if self._logger is not None:
            try:
                self._logger.on_message_received(msg)
            except (OSError, ValueError) as exc:  # a full disk must not stop the joint
                self._log_errors += 1
                self._last_error = repr(exc)
        return True

    def report(self):
        """Counters since construction.

        Returns
        -------
        report : ExporterReport
        """
        return ExporterReport(self._frames_sent, self._bus_errors, self._send_timeouts,
                              self._log_errors, self._last_error)

    def close(self):
        """Flush and close the log, and shut the bus down if the exporter opened it."""
        if self._closed:
            return
        self._closed = True
        try:
            if self._logger is not None:
                self._logger.stop()
        finally:
            self._shutdown_bus()

    def _shutdown_bus(self):
        if self._owns_bus:
            self.bus.shutdown()

    def __enter__(self):
        return self

    def __exit__(self, *exc_info):
        self.close()
