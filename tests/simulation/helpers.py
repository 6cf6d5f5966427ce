"""Shared pieces of the closed-loop tests."""

HORIZON = 60


def arrays(bunch):
    return bunch.data.to_numpy(), bunch.target.to_numpy()


def oracle(y, offset=0.0):
    """A predictor that commands the recorded angle (plus ``offset``) at every step."""
    return lambda windows, index: y[index][:, None] + offset
