"""LSTMBackbone: dropout with one layer, and the output projection."""

import torch

from skprospective.nn import LSTMBackbone


def test_lstm_single_layer_dropout_does_not_warn(recwarn):
    LSTMBackbone(3, 8, hidden_size=4, dropout=0.2)
    assert not [w for w in recwarn if "dropout" in str(w.message)]


def test_lstm_projection_sets_out_features():
    net = LSTMBackbone(3, 8, hidden_size=6, out_features=2)
    assert net.out_features == 2
    assert net(torch.zeros(1, 8, 3)).shape == (1, 2)
    assert LSTMBackbone(3, 8, hidden_size=6).out_features == 6
