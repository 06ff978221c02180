"""The compose `cli` service's entrypoint (alex_platform/zenoh_cli.py): it reads
ALEX_INSECURE and ALEX_TLS as every service does, so `0` is off, not set."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml

from alex_platform import zenoh_cli

ROOT = Path(__file__).resolve().parents[3]


@pytest.fixture
def argv(tmp_path, monkeypatch):
    """The argv the entrypoint would exec, for the environment a test sets."""
    monkeypatch.setenv("ALEX_SECRETS_DIR", str(tmp_path))
    monkeypatch.setenv("ALEX_ZENOH_CONNECT", "tcp/127.0.0.1:7447")
    for name in ("ALEX_INSECURE", "ALEX_TLS", "ALEX_ZENOH_CONFIG"):
        monkeypatch.delenv(name, raising=False)
    ran: list[list[str]] = []
    monkeypatch.setattr(zenoh_cli.os, "execvp", lambda _file, args: ran.append(args))

    def run(**env: str) -> list[str]:
        for name, value in env.items():
            monkeypatch.setenv(name, value)
        zenoh_cli.main(["liveliness", "get", "-k", "alex/**"])
        return ran.pop()

    return run


def test_a_locked_bus_logs_in_as_user_whatever_off_is_spelt(argv, tmp_path):
    login = ["--config", str(tmp_path / "user.json5")]
    for off in ("", "0", "false", "no", "off", "FALSE"):
        args = argv(ALEX_INSECURE=off)
        assert args[:3] == ["zenoh", "--mode", "client"], off
        assert " ".join(login) in " ".join(args), off
        assert args[-4:] == ["liveliness", "get", "-k", "alex/**"]
    for on in ("1", "true", "yes", "on"):
        assert "--config" not in argv(ALEX_INSECURE=on), on


def test_tls_by_the_same_rule(argv, tmp_path):
    args = argv(ALEX_TLS="1")
    assert args[args.index("--connect") + 1] == "tls/127.0.0.1:7447"
    assert f'transport/link/tls/root_ca_certificate:"{tmp_path / "tls/ca.pem"}"' in args
    args = argv(ALEX_TLS="0")
    assert args[args.index("--connect") + 1] == "tcp/127.0.0.1:7447"
    assert not any("root_ca" in a for a in args)


def test_a_bad_flag_is_one_line_and_exit_2(argv, capsys):
    with pytest.raises(SystemExit) as stop:
        argv(ALEX_INSECURE="maybe")
    assert stop.value.code == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "ALEX_INSECURE" in err


def test_compose_cli_service_runs_it():
    cli = yaml.safe_load((ROOT / "compose.yaml").read_text())["services"]["cli"]
    assert cli["entrypoint"] == ["python", "-m", "alex_platform.zenoh_cli"]
