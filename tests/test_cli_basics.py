from netsim.cli import run


def test_no_command_is_usage_error(capsys):
    assert run([]) == 2


def test_unknown_option_exits_2(capsys):
    import pytest
    with pytest.raises(SystemExit) as e:
        run(["--no-such-option"])
    assert e.value.code == 2
