"""FSD's foreground selection and its warm-up: the schedule, top-k over the whole batch,
thresholds, the rule that every sample reaches the heads; the hook through the registry."""
import pytest
import torch
from mmdet3d.registry import HOOKS

from ctrl_plugin.models.task_modules import foreground_schedule, select_foreground

THR = (0.30, 0.25, 0.25)


def test_schedule_warm_up_buffer_and_plain():
    assert foreground_schedule(0, THR).topk and foreground_schedule(3999, THR).topk
    s = foreground_schedule(4000, THR)
    assert not s.topk and s.thresholds == pytest.approx((0.60, 0.55, 0.55))
    assert foreground_schedule(8000, THR).thresholds == pytest.approx((0.45, 0.40, 0.40))
    assert foreground_schedule(12000, THR).thresholds == pytest.approx(THR)
    assert foreground_schedule(50000, THR).thresholds == pytest.approx(THR)
    assert foreground_schedule(None, THR) == (False, THR)  # test


def test_topk_is_over_the_whole_batch_and_thresholds_are_strict():
    scores = torch.tensor([[0.9, 0.1, 0.3], [0.8, 0.2, 0.25], [0.1, 0.9, 0.2],
                           [0.7, 0.3, 0.9]])
    batch = torch.tensor([0, 0, 1, 1])
    m = select_foreground(scores, batch, 2, foreground_schedule(0, THR), topk=(2, 1, 1))
    # class 0: sample 1 had none in the top 2 -> its first point is added
    assert m[:, 0].tolist() == [True, True, True, False]
    m = select_foreground(scores, batch, 2, foreground_schedule(None, THR))
    assert m[:, 2].tolist() == [True, False, False, True]  # 0.25 is not > 0.25
    assert m[:, 1].tolist() == [True, False, True, True]  # sample 0 starved -> its first added


def test_only_starved_samples_are_forced():
    scores = torch.tensor([[0.1, 0.0, 0.0], [0.2, 0.0, 0.0], [0.1, 0.0, 0.0],
                           [0.9, 0.0, 0.0]])
    batch = torch.tensor([0, 0, 1, 1])
    m = select_foreground(scores, batch, 2, foreground_schedule(None, THR))
    # class 0: sample 0 has none -> its first point; sample 1 keeps just its own (index 3)
    assert m[:, 0].tolist() == [True, False, False, True]
    # a sample's mask does not depend on its batch mates
    alone = select_foreground(scores[2:], batch[2:] - 1, 1, foreground_schedule(None, THR))
    assert torch.equal(alone, m[2:])


def test_no_points():
    m = select_foreground(torch.zeros((0, 3)), torch.zeros(0, dtype=torch.int64), 2,
                          foreground_schedule(None, THR))
    assert m.shape == (0, 3)


def test_hook_hands_the_iteration_to_the_unwrapped_model():
    class Model(torch.nn.Module):
        fsd_iteration = None

    class Wrapped(torch.nn.Module):
        def __init__(self):
            super().__init__()
            self.module = Model()

    class Runner:
        model = Wrapped()
        iter = 4321

    hook = HOOKS.build(dict(type='FSDWarmupHook'))
    runner = Runner()
    hook.before_train_iter(runner, 0)
    assert runner.model.module.fsd_iteration == 4321
    hook.before_val_epoch(runner)
    assert runner.model.module.fsd_iteration is None
