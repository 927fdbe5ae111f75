"""The entry point reads a vector option whose first value is negative, as argparse alone does not."""

import pytest

from service.cli.main import build_parser, join_negative_values, value_options
from service.cli.options import parse_finger_weights, parse_numbers, scene_options


def _parse(*argv):
    parser = build_parser()
    return parser.parse_args(join_negative_values(list(argv), value_options(parser)))


@pytest.mark.parametrize("command", ["grasp", "contact-maps"])
def test_a_camera_with_a_negative_x(command):
    args = _parse(command, "view.npy", "--camera", "-0.13,0.19,0.47", "--out", "o.json")
    assert args.camera == "-0.13,0.19,0.47"
    camera, plane = scene_options(args)
    assert camera == [-0.13, 0.19, 0.47] and plane is None


def test_every_vector_option_takes_a_negative_first_value():
    args = _parse(
        "grasp", "view.npy",
        "--support-plane", "-0.5,0,0.866,-.02,1e-3,0",
        "--intrinsics", "-500,500,-1.5e2,120",
        "--finger-weights", "-1,1,1,1,1",
        "--contact-region", "-1",
        "--avoid-region", "-2.5",
        "--seed", "-3",
        "--out", "o.json",
    )  # fmt: skip
    assert parse_numbers(args.support_plane, 6, "--support-plane", "support_plane") == [-0.5, 0, 0.866, -0.02, 0.001, 0]
    assert parse_numbers(args.intrinsics, 4, "--intrinsics", "intrinsics") == [-500, 500, -150, 120]
    assert parse_finger_weights(args.finger_weights) == (-1, 1, 1, 1, 1)
    assert (args.contact_region, args.avoid_region, args.seed) == ("-1", "-2.5", -3)


def test_options_and_flags_are_left_alone():
    parser = build_parser()
    options = value_options(parser)
    assert "--camera" in options and "--keep-outliers" not in options
    # A flag that takes no value is not joined to the number after it, and an option's own value
    # that is not a number stays separate.
    assert join_negative_values(["--keep-outliers", "-1"], options) == ["--keep-outliers", "-1"]
    assert join_negative_values(["--camera", "-x,1,2"], options) == ["--camera", "-x,1,2"]
    assert join_negative_values(["--camera", "--out"], options) == ["--camera", "--out"]
    assert join_negative_values(["--camera", "-1,2,3"], options) == ["--camera=-1,2,3"]


def test_a_bad_vector_is_still_an_error_that_names_it(capsys):
    with pytest.raises(SystemExit):
        _parse("grasp", "view.npy", "--camera", "-x,1,2")
    assert "--camera" in capsys.readouterr().err
