"""`graingrasp train`: options left out keep the training configs' defaults, given ones reach them."""

import argparse

from model.classifier.train import ClassifierTrainConfig as ClassifierTrain
from model.cvae.train import CVAETrainConfig as CVAETrain
from service.cli import train


def _parse(*argv: str) -> argparse.Namespace:
    ap = argparse.ArgumentParser()
    train.register(ap.add_subparsers(dest="command"))
    return ap.parse_args(["train", *argv])


def test_left_out_options_keep_the_config_defaults():
    args = _parse("cvae", "--data", "d1", "d2", "--out", "runs/c")
    assert train._given(args, train.CVAE_FIELDS) == {}
    args = _parse("classifier", "--data", "d", "--out", "runs/k")
    assert train._given(args, train.CLASSIFIER_FIELDS) == {} and args.hold_head and args.width is None


def test_given_options_reach_the_configs():
    args = _parse("cvae", "--data", "d", "--out", "o", "--epochs", "3", "--holding-only", "--target", "proposal")
    cfg = CVAETrain(data_dir="d", out_dir="o", **train._given(args, train.CVAE_FIELDS))
    assert (cfg.epochs, cfg.holding_only, cfg.target) == (3, True, "proposal")
    assert cfg.batch_size == CVAETrain("d", "o").batch_size  # the rest as the config has them
    args = _parse("classifier", "--data", "d", "--out", "o", "--model", "mano", "--rank-weight", "0.5")
    cfg = ClassifierTrain(data_dir="d", out_dir="o", **train._given(args, train.CLASSIFIER_FIELDS))
    assert (cfg.hand_model, cfg.rank_weight, cfg.epochs) == ("mano", 0.5, ClassifierTrain("d", "o").epochs)


def test_completion_options_reach_its_configs_and_a_bad_one_is_refused(tmp_path):
    import pytest

    from model.completion.train import CompletionTrainConfig
    from model.errors import InputError

    args = _parse("completion", "--data", "v", "--out", "o")
    assert train._given(args, ("epochs", "quantile")) == {} and args.local_k == 0
    args = _parse("completion", "--data", "v", "--out", "o", "--quantile", "0.6", "--local-k", "16")
    cfg = CompletionTrainConfig(**train._given(args, ("epochs", "batch_size", "lr", "seed", "quantile")))
    assert (cfg.quantile, cfg.epochs, args.local_k) == (0.6, CompletionTrainConfig().epochs, 16)
    with pytest.raises(InputError, match="local-k"):
        train.cmd_completion(_parse("completion", "--data", "v", "--out", str(tmp_path / "o"), "--local-k", "-1"))
    args = _parse("publish-completion", "--views", "v", "--run", "r", "--turns", "4")
    assert args.turns == 4
