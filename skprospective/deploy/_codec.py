"""Frame codec: joint commands <-> CAN payload bytes, with rolling counter and CRC."""

from dataclasses import dataclass
from pathlib import Path

import cantools
import numpy as np

DEFAULT_DBC = Path(__file__).with_name("joint_command.dbc")
"""Path of the DBC shipped with the package (message ``JointPositionCommand``, id 0x200)."""

#: The signals that carry the locomotion mode (all four, or the codec ignores the mode).
MODE_SIGNALS = ("ModeValid", "ModeAuto", "ActiveMode", "ModeConfidence")


def _crc8_table(poly):
    table = []
    for byte in range(256):
        crc = byte
        for _ in range(8):
            crc = ((crc << 1) ^ poly) & 0xFF if crc & 0x80 else (crc << 1) & 0xFF
        table.append(crc)
    return tuple(table)


_CRC8_J1850 = _crc8_table(0x1D)


def crc8_sae_j1850(data):
    """CRC-8/SAE-J1850 of ``data`` (poly 0x1D, init 0xFF, final XOR 0xFF).

    The same CRC as AUTOSAR's ``Crc_CalculateCRC8``, so most device firmware
    already has it.

    Parameters
    ----------
    data : bytes-like

    Returns
    -------
    crc : int

    Examples
    --------
    >>> from skprospective.deploy import crc8_sae_j1850
    >>> hex(crc8_sae_j1850(b"123456789"))  # the catalogue check value
    '0x4b'
    """
    crc = 0xFF
    for byte in bytes(data):
        crc = _CRC8_J1850[crc ^ byte]
    return crc ^ 0xFF


@dataclass(frozen=True)
class DecodedCommand:
    """One decoded joint-command frame (the fields are also its attributes).

    Parameters
    ----------
    values : ndarray of shape (n_signals,)
        Joint angles in signal order (physical units, e.g. degrees).
    counter : int
        Rolling counter carried by the frame.
    checksum_ok : bool
        Whether the frame's checksum matches its payload.
    signals : dict
        Every signal of the message as decoded by cantools.
    joint_valid : ndarray of shape (n_signals,), dtype=bool
        Per command signal, whether its valid flag is set (True for a signal
        without a flag in the DBC).
    mode : int or None, default=None
        Index of the task head in command (``ActiveMode``), None when the frame says
        there is none (``ModeValid`` 0) or the DBC has no mode signals.
    confidence : float or None, default=None
        The mode recogniser's probability of ``mode`` (``ModeConfidence``), None when
        the mode was set by hand (``ModeAuto`` 0) or there is no mode.
    """

    values: np.ndarray
    counter: int
    checksum_ok: bool
    signals: dict
    joint_valid: np.ndarray
    mode: int | None = None
    confidence: float | None = None


class JointCommandCodec:
    """Encode joint commands into CAN payloads (and back) with cantools.

    Encoding keeps cantools' strict range checking on: a value outside a
    signal's DBC range raises :class:`cantools.database.EncodeError` instead
    of being silently wrapped or clipped. The checksum is
    :func:`crc8_sae_j1850` over every payload byte except the checksum byte,
    in order, so it must be a whole, unsigned byte in the DBC.

    Parameters
    ----------
    dbc : str, path or None, default=None
        DBC file; ``None`` uses the shipped :data:`DEFAULT_DBC`.
    message : str, default="JointPositionCommand"
        Name of the message to encode.
    signals : sequence of str or None, default=None
        Signal receiving each command value, in order. ``None`` means every
        signal of the message except ``counter`` and ``checksum`` (for the
        default DBC: ``("KneeAngle", "AnkleAngle")``).
    counter : str or None, default="Counter"
        Rolling-counter signal (unsigned, scale 1), ``None`` if the message
        has none.
    checksum : str or None, default="Checksum"
        Checksum signal (one byte), ``None`` if the message has none.
    constants : dict or None, default=None
        Fixed values for the message's other signals; signals in neither
        ``signals`` nor ``constants`` get their DBC initial value, or 0.
    valid_flags : "auto", dict or None, default="auto"
        Per-joint valid flags: a mapping from a command signal to a one-bit
        signal that :meth:`encode` sets to 1 when that signal is sent. Every
        flag of a signal that is *not* sent stays 0, so a device can tell
        "not commanded" from a 0° set-point. ``"auto"`` pairs each
        ``<Joint>Angle`` signal of the message with ``<Joint>Valid`` where
        the DBC has one (the default DBC: ``KneeValid``, ``AnkleValid``);
        ``None`` uses no flags.

    Notes
    -----
    The locomotion mode travels in four signals when the message has all of them
    (the default DBC does): ``ActiveMode`` (index of the task head in command),
    ``ModeConfidence`` (the recogniser's probability of it), ``ModeValid`` (1 when
    ``ActiveMode`` means something) and ``ModeAuto`` (1 when the recogniser chose it).
    :meth:`encode` fills them from its ``mode`` and ``confidence`` arguments; a
    message without them ignores both (``has_mode`` is False).

    Attributes
    ----------
    message : cantools.database.can.Message
    signals : tuple of str
    lower, upper : ndarray of shape (n_signals,)
        DBC range of each command signal (physical units).
    resolution : ndarray of shape (n_signals,)
        Scale of each command signal (0.01 deg in the default DBC).
    valid_flags : dict of str to str
        Flag signal of every flagged signal of the message (sent or not).
    counter_modulo : int
        Number of distinct counter values (256 in the default DBC).
    has_mode : bool
        Whether the message carries the locomotion mode (see Notes).
    n_modes : int
        How many mode indices ``ActiveMode`` can carry (16 in the default DBC; 0
        without mode signals).

    Examples
    --------
    >>> from skprospective.deploy import JointCommandCodec
    >>> codec = JointCommandCodec(signals=["AnkleAngle"])
    >>> data = codec.encode([12.34], counter=7)
    >>> decoded = codec.decode(data)
    >>> decoded.values, decoded.counter, decoded.checksum_ok
    (array([12.34]), 7, True)
    >>> decoded.signals["AnkleValid"], decoded.signals["KneeValid"]  # the knee is not commanded
    (1, 0)
    >>> decoded = codec.decode(codec.encode([5.0], mode=2, confidence=0.94))
    >>> decoded.mode, decoded.confidence  # head 2, chosen by the recogniser at p = 0.94
    (2, 0.94)
    """

    def __init__(self, dbc=None, message="JointPositionCommand", signals=None, *,
                 counter="Counter", checksum="Checksum", constants=None, valid_flags="auto"):
        db = cantools.database.load_file(str(DEFAULT_DBC if dbc is None else dbc))
        self.message = db.get_message_by_name(message)
        by_name = {s.name: s for s in self.message.signals}
        self.valid_flags = _valid_flags(valid_flags, by_name)
        self.has_mode = all(name in by_name for name in MODE_SIGNALS)
        special = {counter, checksum} - {None}
        if self.has_mode:
            special |= set(MODE_SIGNALS)
        for name in special | set(signals or ()) | set(constants or {}):
            if name not in by_name:
                raise ValueError(f"Signal {name!r} is not in message {message!r}; "
                                 f"it has {sorted(by_name)}.")
        flags = set(self.valid_flags.values())
        if signals is None:
            signals = [name for name in by_name if name not in special | flags]
        self.signals = tuple(signals)
        if not self.signals or (special | flags) & set(self.signals):
            raise ValueError("signals must be a non-empty list without the counter/checksum "
                             "and valid flags.")
        self.counter = counter
        self.checksum = checksum
        command = [by_name[name] for name in self.signals]
        self.lower = np.array([_bound(s.minimum, s, low=True) for s in command])
        self.upper = np.array([_bound(s.maximum, s, low=False) for s in command])
        self.resolution = np.array([float(s.scale) for s in command])

        self._template = {name: _default_value(sig) for name, sig in by_name.items()}
        self._template.update({flag: 0 for flag in flags})
        self._template.update(constants or {})
        self._template.update({self.valid_flags[name]: 1 for name in self.signals
                               if name in self.valid_flags})
        self.counter_modulo = 1
        if counter is not None:
            sig = by_name[counter]
            if sig.is_signed or sig.scale != 1 or sig.offset != 0:
                raise ValueError(f"Counter signal {counter!r} must be unsigned with scale 1.")
            top = sig.maximum if sig.maximum is not None else 2 ** sig.length - 1
            self.counter_modulo = int(top) + 1
        self._checksum_byte = None if checksum is None else self._find_checksum_byte(by_name)
        self.n_modes = 0
        if self.has_mode:
            sig = by_name["ActiveMode"]
            top = sig.maximum if sig.maximum is not None else 2 ** sig.length - 1
            self.n_modes = int(top) + 1
            self._confidence_scale = float(by_name["ModeConfidence"].scale)

    def _find_checksum_byte(self, by_name):
        sig = by_name[self.checksum]
        if sig.length != 8 or sig.is_signed or sig.scale != 1 or sig.offset != 0:
            raise ValueError(f"Checksum signal {self.checksum!r} must be one unsigned byte.")
        # Locate the byte by encoding 0x00 and 0xFF: works for either byte order.
        zero = dict(self._template, **{self.checksum: 0})
        full = dict(self._template, **{self.checksum: 0xFF})
        a = self.message.encode(zero, strict=False)
        b = self.message.encode(full, strict=False)
        diff = [i for i in range(len(a)) if a[i] != b[i]]
        if len(diff) != 1 or a[diff[0]] ^ b[diff[0]] != 0xFF:
            raise ValueError(f"Checksum signal {self.checksum!r} must be byte-aligned.")
        return diff[0]

    def _crc(self, data):
        i = self._checksum_byte
        return crc8_sae_j1850(data[:i] + data[i + 1:])

    def encode(self, values, counter=0, *, mode=None, confidence=None):
        """Payload bytes for one command.

        Parameters
        ----------
        values : float or array-like of shape (n_signals,)
            Command per signal, in physical units.
        counter : int, default=0
            Rolling counter value (taken modulo ``counter_modulo``).
        mode : int or None, default=None
            Index of the task head in command (None: ``ModeValid`` 0). Ignored when
            the message has no mode signals.
        confidence : float or None, default=None
            The recogniser's probability of ``mode``, clipped to [0, 1] and rounded to
            the signal's resolution (None: the mode was set by hand, ``ModeAuto`` 0).

        Returns
        -------
        data : bytes

        Raises
        ------
        cantools.database.EncodeError
            If a value is not finite or lies outside its signal's DBC range
            (strict encoding).
        """
        values = np.asarray(values, dtype=np.float64).reshape(-1)
        if values.shape[0] != len(self.signals):
            raise ValueError(f"Expected {len(self.signals)} value(s) for signals "
                             f"{self.signals}, got {values.shape[0]}.")
        if not np.all(np.isfinite(values)):
            # cantools would fail with a bare ValueError; keep one error type for
            # "this value must not be encoded".
            raise cantools.database.EncodeError(
                f"Non-finite command {values} for {self.signals}; run a SafetyLimiter first.")
        data = dict(self._template)
        # cantools needs Python floats (numpy scalars break its range check).
        data.update(zip(self.signals, values.tolist(), strict=True))
        if self.counter is not None:
            data[self.counter] = int(counter) % self.counter_modulo
        if self.has_mode:
            data.update(self._mode_signals(mode, confidence))
        if self.checksum is None:
            return self.message.encode(data, strict=True)
        data[self.checksum] = 0
        payload = bytearray(self.message.encode(data, strict=True))
        payload[self._checksum_byte] = self._crc(payload)
        return bytes(payload)

    def _mode_signals(self, mode, confidence):
        if mode is None:
            return {"ModeValid": 0, "ModeAuto": 0, "ActiveMode": 0, "ModeConfidence": 0.0}
        mode = int(mode)
        if not 0 <= mode < self.n_modes:
            raise ValueError(f"Mode index {mode} does not fit the DBC's ActiveMode "
                             f"(0..{self.n_modes - 1}).")
        if confidence is None or not np.isfinite(confidence):
            return {"ModeValid": 1, "ModeAuto": 0, "ActiveMode": mode, "ModeConfidence": 0.0}
        steps = round(min(max(float(confidence), 0.0), 1.0) / self._confidence_scale)
        # On the signal's grid and never above its maximum of 1 (strict encoding).
        value = min(steps * self._confidence_scale, 1.0)
        return {"ModeValid": 1, "ModeAuto": 1, "ActiveMode": mode, "ModeConfidence": value}

    def decode(self, data):
        """Decode one payload and check its checksum.

        Parameters
        ----------
        data : bytes-like

        Returns
        -------
        decoded : DecodedCommand
        """
        data = bytes(data)
        signals = self.message.decode(data, decode_choices=False)
        values = np.array([float(signals[name]) for name in self.signals])
        counter = int(signals[self.counter]) if self.counter is not None else 0
        ok = True if self.checksum is None else self._crc(data) == data[self._checksum_byte]
        joint_valid = np.array([int(signals[self.valid_flags[name]]) == 1
                                if name in self.valid_flags else True for name in self.signals])
        mode = confidence = None
        if self.has_mode and int(signals["ModeValid"]) == 1:
            mode = int(signals["ActiveMode"])
            if int(signals["ModeAuto"]) == 1:
                confidence = round(float(signals["ModeConfidence"]), 3)
        return DecodedCommand(values=values, counter=counter, checksum_ok=ok, signals=signals,
                              joint_valid=joint_valid, mode=mode, confidence=confidence)


def _valid_flags(spec, by_name):
    """Command signal -> its one-bit valid flag, checked against the message."""
    if spec is None:
        return {}
    if isinstance(spec, str):
        if spec != "auto":
            raise ValueError(f'valid_flags must be "auto", a dict or None, got {spec!r}.')
        spec = {name: name[: -len("Angle")] + "Valid" for name in by_name
                if name.endswith("Angle") and name[: -len("Angle")] + "Valid" in by_name}
    for name, flag in spec.items():
        for signal in (name, flag):
            if signal not in by_name:
                raise ValueError(f"Valid-flag signal {signal!r} is not in the message.")
        sig = by_name[flag]
        if sig.length != 1 or sig.is_signed or sig.scale != 1 or sig.offset != 0:
            raise ValueError(f"Valid flag {flag!r} must be one unsigned bit.")
    return dict(spec)


def _bound(value, signal, low):
    if value is not None:
        return float(value)
    # No [min|max] in the DBC: the raw integer range is the only limit.
    raw = (-(2 ** (signal.length - 1)) if low else 2 ** (signal.length - 1) - 1) \
        if signal.is_signed else (0 if low else 2 ** signal.length - 1)
    return float(raw * signal.scale + signal.offset)


def _default_value(signal):
    if signal.initial is not None:
        return signal.initial
    low = signal.minimum if signal.minimum is not None else -np.inf
    high = signal.maximum if signal.maximum is not None else np.inf
    return 0 if low <= 0 <= high else low
