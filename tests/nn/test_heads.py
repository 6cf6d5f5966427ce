"""Task heads: a new head starts at random, or as a copy of the last one."""

import pytest
import torch

from skprospective.nn import MultiTaskNet, TCNBackbone


def _net(shared_head=False):
    torch.manual_seed(0)
    return MultiTaskNet(TCNBackbone(2, 8, channels=4), n_outputs=1, head_hidden=5,
                        shared_head=shared_head)


def _flat(head):
    return torch.cat([p.detach().ravel() for p in head.parameters()])


def test_a_copied_head_starts_equal_and_is_trained_apart():
    net = _net()
    net.add_task()
    with torch.no_grad():
        for p in net.heads[0].parameters():
            p.add_(1.0)  # as if trained
    net.add_task(copy_last=True)
    assert torch.equal(_flat(net.heads[1]), _flat(net.heads[0]))
    with torch.no_grad():
        next(net.heads[1].parameters()).zero_()
    assert not torch.equal(_flat(net.heads[1]), _flat(net.heads[0]))  # no shared tensors
    net.add_task()
    assert not torch.equal(_flat(net.heads[2]), _flat(net.heads[1]))


@pytest.mark.parametrize("copy_last", [False, True])
def test_copying_leaves_the_random_stream_as_a_random_start_does(copy_last):
    net = _net()
    net.add_task()
    net.add_task(copy_last=copy_last)
    after = torch.rand(3)
    reference = _net()
    reference.add_task()
    reference.add_task()
    assert torch.equal(after, torch.rand(3))
    assert len(net.heads) == len(reference.heads) == 2


def test_the_first_head_and_a_shared_head_ignore_copy_last():
    net = _net()
    net.add_task(copy_last=True)
    reference = _net()
    reference.add_task()
    assert torch.equal(_flat(net.heads[0]), _flat(reference.heads[0]))
    shared = _net(shared_head=True)
    shared.add_task(copy_last=True)
    shared.add_task(copy_last=True)
    assert len(shared.heads) == 1 and shared.n_tasks == 2
