"""The bad-input matrix: every expected failure is one line ``acejax <command>: ...`` on
stderr and exit status 2, refused before any work; unexpected errors keep their traceback."""

import json
import os
import socket
import subprocess
import sys

import pytest

from acejax import cli
from acejax.run.lock import RunLock

TINY = ["--suite", "demo-eqa", "--episodes", "1", "--batch", "1", "--budget", "2",
        "--resolution", "64", "--no-progress"]


def _main(argv) -> int:
    try:
        return cli.main(argv)
    except SystemExit as e:  # argparse's usage errors exit from parse_args
        return e.code


def _fails(capsys, argv, match, command="acejax run"):
    rc = _main(argv)
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2, err
    assert len(err) == 1 and err[0].startswith(command + ": "), err
    assert match in err[0], err[0]
    return err[0]


@pytest.mark.parametrize("extra, match", [
    (["--methods", "ace,foo"], "unknown method 'foo'"),
    (["--vlm", "gemini"], "or openai (the model goes in --model) (gemini)"),
    (["--vlm", "sim:superb"], "unknown simulated VLM strength 'superb'"),
    (["--resolution", "0"], "--resolution must be >= 8 (0)"),
    (["--budget", "0"], "--budget must be >= 1 (0)"),
    (["--episodes", "0"], "--episodes must be >= 1 (0)"),
    (["--checkpoint-every", "-1"], "--checkpoint-every must be >= 0 (-1)"),
    (["--budget", "x"], "argument --budget: invalid int value: 'x'"),
    (["--suite", "nope"], "unknown suite 'nope'"),
])
def test_bad_arguments(capsys, tmp_path, extra, match):
    _fails(capsys, ["run"] + TINY + ["--out", str(tmp_path / "o")] + extra, match)
    assert not (tmp_path / "o").exists()  # refused before the folder was made


def test_no_api_key(capsys, tmp_path, monkeypatch):
    monkeypatch.delenv("OPENAI_API_KEY", raising=False)
    _fails(capsys, ["run"] + TINY + ["--vlm", "openai", "--out", str(tmp_path / "o")],
           "no API key; set $OPENAI_API_KEY")


def test_bad_out_folders(capsys, tmp_path):
    (tmp_path / "file").write_text("x")
    _fails(capsys, ["run"] + TINY + ["--out", str(tmp_path / "file")], "is a file, not a folder")
    (tmp_path / "mine").mkdir()
    (tmp_path / "mine" / "thesis.tex").write_text("x")
    _fails(capsys, ["run"] + TINY + ["--out", str(tmp_path / "mine")],
           "not empty and not an acejax run (holds thesis.tex")
    _fails(capsys, ["run"] + TINY + ["--out", str(tmp_path / "none"), "--resume"],
           "no run to resume")
    _fails(capsys, ["run"] + TINY + ["--out", "/sys/acejax-test-out"], "cannot be written")


def test_resume_with_other_settings_and_a_held_folder(capsys, tmp_path):
    out = tmp_path / "run"
    out.mkdir()
    (out / "run.json").write_text(json.dumps({"suite": "demo-eqa", "budget": 2, "vlm": "sim",
                                              "methods": ["ace", "baseline-2"]}))
    _fails(capsys, ["run"] + TINY + ["--out", str(out), "--resume", "--budget", "5",
                                     "--vlm", "sim:weak"],
           'budget: 2 -> 5; vlm: "sim" -> "sim:weak"')
    with RunLock(out, "acejax sweep"):
        _fails(capsys, ["run"] + TINY + ["--out", str(out), "--resume"],
               f"is in use by pid {os.getpid()} (acejax sweep)")


def test_a_file_that_is_not_a_cache(capsys, tmp_path):
    (tmp_path / "c.sqlite").write_text("not a database\n" * 100)
    _fails(capsys, ["run"] + TINY + ["--out", str(tmp_path / "o"), "--cache",
                                     str(tmp_path / "c.sqlite")], "c.sqlite: cannot open")


def test_ctrl_c_says_how_to_resume_and_bugs_keep_their_traceback(capsys, monkeypatch, tmp_path):
    from acejax.run import commands

    def interrupted(args):
        raise KeyboardInterrupt

    monkeypatch.setattr(commands, "main", interrupted)
    argv = ["run"] + TINY + ["--out", str(tmp_path)]
    line = _fails(capsys, argv, "interrupted; resume with: acejax run --suite demo-eqa")
    assert line.endswith(f"--out {tmp_path} --resume")

    def bug(args):
        raise KeyError("a bug")

    monkeypatch.setattr(commands, "main", bug)
    with pytest.raises(KeyError):
        cli.main(argv)


def test_version_and_lists(capsys):
    with pytest.raises(SystemExit) as e:
        cli.main(["--version"])
    assert e.value.code == 0 and capsys.readouterr().out.startswith("acejax ")
    assert cli.main(["list", "methods"]) == 0
    out = capsys.readouterr().out
    assert ["ace", "full", "ACE"] in [line.split() for line in out.splitlines()]
    assert cli.main(["list", "presets"]) == 0 and "sim:weak" in capsys.readouterr().out


def test_unreachable_vlm_server_stops_the_run_loudly(tmp_path):
    """A run against a server nobody answers at ends with exit 2 and one line naming the URL
    (not rc 0 and a table of fallbacks), keeping its folder resumable."""
    s = socket.socket()
    s.bind(("127.0.0.1", 0))
    url = f"http://127.0.0.1:{s.getsockname()[1]}/v1"
    s.close()
    out = tmp_path / "o"
    # the golden demo run's suite and shapes: its programs (test_driver, which starts first)
    # are in the session's compile cache
    demo = ["--suite", "demo", "--episodes", "1", "--batch", "3", "--budget", "4",
            "--resolution", "64", "--no-progress"]
    r = subprocess.run([sys.executable, "-m", "acejax.cli", "run"] + demo
                       + ["--methods", "ace", "--vlm", "openai", "--base-url", url,
                          "--vlm-retries", "0", "--out", str(out)],
                       env={**os.environ, "OPENAI_API_KEY": "EMPTY"}, capture_output=True,
                       text=True, timeout=600)
    assert r.returncode == 2, r.stderr
    last = r.stderr.strip().splitlines()[-1]
    assert last.startswith(f"acejax run: VLM at {url}: 5 calls in a row failed"), last
    assert last.endswith(f"--out {out} --resume")
    assert json.loads((out / "run.json").read_text())["provenance"]["vlm_endpoint"] == url
    assert not (out / "summary.md").exists()
