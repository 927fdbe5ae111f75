import torch

from model.io.checkpoint import resume, save_checkpoint


def _parts(seed: int):
    torch.manual_seed(seed)
    net = torch.nn.Linear(3, 2)
    opt = torch.optim.Adam(net.parameters(), lr=0.1)
    sched = torch.optim.lr_scheduler.StepLR(opt, step_size=1, gamma=0.5)
    return net, opt, sched


def test_a_run_resumes_where_its_checkpoint_left_it(tmp_path):
    net, opt, sched = _parts(0)
    net(torch.ones(4, 3)).sum().backward()
    opt.step()
    sched.step()
    save_checkpoint(tmp_path / "checkpoint.pt", net, opt, 3, 0.75, sched)
    assert not (tmp_path / "checkpoint.tmp").exists()
    other, other_opt, other_sched = _parts(1)
    assert resume(tmp_path / "checkpoint.pt", other, other_opt, other_sched) == (3, 0.75)
    torch.testing.assert_close(other.weight, net.weight)
    assert other_sched.get_last_lr() == [0.05]
    assert other_opt.state_dict()["state"][0]["step"] == 1


def test_no_checkpoint_is_a_fresh_start(tmp_path):
    net, opt, _ = _parts(0)
    before = net.weight.detach().clone()
    assert resume(tmp_path / "none.pt", net, opt) == (0, -1.0)
    torch.testing.assert_close(net.weight, before)
