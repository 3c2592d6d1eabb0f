from netsim.cli import run


def test_no_command_is_usage_error(capsys):
    assert run([]) == 2


def test_unknown_option_exits_2(capsys):
    import pytest
    with pytest.raises(SystemExit) as e:
        run(["--no-such-option"])
    assert e.value.code == 2


def test_a_closed_output_pipe_is_not_a_traceback(tmp_path):
    """``netsim ... | head``: the reader leaves before netsim has printed all; netsim exits 0
    quietly. A subprocess whose stdout is a pipe closed at once, printing far more than a pipe
    holds."""
    import subprocess
    import sys
    code = ("import netsim.cli as c\n"
            "def big():\n"
            "    for _ in range(20000):\n"
            "        print('x' * 80)\n"
            "    return 0\n"
            "c.run = big\n"
            "c.main()\n")
    p = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE, cwd=tmp_path,
                         env={**__import__("os").environ,
                              "PYTHONPATH": str(__import__("pathlib").Path(__file__).parents[1])})
    p.stdout.readline()
    p.stdout.close()
    err = p.stderr.read().decode()
    assert p.wait(timeout=60) == 0, err
    assert "Traceback" not in err and "BrokenPipe" not in err
