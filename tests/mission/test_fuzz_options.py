"""Issue 45's options fuzzer for the MAVLink side: ``ssm serve`` given any option value (for
a fraction of a second, on 127.0.0.1), and ``ssm upload`` / ``download`` / ``diff`` given any
option value against an ``ssm serve`` playing ArduPilot. The promise of the README: exit 0
or 1, or 2 with exactly one line on stderr; never a traceback; and the vehicle still takes
a valid upload afterwards. The derandomised budget of tests/ssm/test_fuzz_inputs.py
(SSM_FUZZ_EXAMPLES, SSM_FUZZ_RANDOM), halved."""

from __future__ import annotations

import socket

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from mission_testkit import GEO, LOCALHOST, hundred_item_mission, start_serve, stop_process

from mission.qgc_plan import write_plan
from mission.wpl import write_wpl
from ssm.cli import main
from tests.ssm.test_fuzz_inputs import FUZZ
from tests.ssm.test_fuzz_options import NUMBER, _exit_code

HALF = settings(FUZZ, max_examples=max(10, FUZZ.max_examples // 2))


def _free_port() -> int:
    with socket.socket() as s:
        s.bind((LOCALHOST, 0))
        return s.getsockname()[1]


def _promise(capsys, code: int) -> None:
    err = capsys.readouterr().err
    assert "Traceback" not in err, err
    assert code in (0, 1, 2), (code, err)
    if code == 2:
        assert err.count("\n") == 1, err


@pytest.fixture(scope="module")
def served():
    port = _free_port()
    proc = start_serve(f"tcpin:{LOCALHOST}:{port}", "--origin",
                       f"{GEO.lat},{GEO.lon},{GEO.alt_amsl},{GEO.heading_deg}", duration=600)
    yield f"tcp:{LOCALHOST}:{port}"
    stop_process(proc)


def test_serve_keeps_the_promise_for_any_option_value(capsys):
    names = ["--vehicle", "--origin", "--start", "--speed", "--turn-radius", "--height",
             "--speedup", "--rate", "--system", "--item-timeout", "--retries", "--firmware"]
    value = st.one_of(NUMBER, st.sampled_from(["dubins", "jsbsim:aerosonde", "jsbsim:nosuch",
                                               "px4", "ardupilot", "47.4,8.5,488",
                                               "47.4,8.5,488,30", "0,0,0", "1,2"]))
    flags = st.lists(st.sampled_from(["--no-home-item"]), max_size=1)

    @HALF
    @given(st.lists(st.tuples(st.sampled_from(names), value), min_size=1, max_size=3), flags)
    def check(options, flag):
        argv = ["serve", *flag]
        for name, v in options:
            argv += [name, v]
        # last, so that no drawn value overrides them: this machine only, a fraction of a second
        argv += ["--connect", f"udpout:{LOCALHOST}:{_free_port()}", "--duration", "0.3"]
        _promise(capsys, _exit_code(argv))

    check()


def test_upload_download_and_diff_keep_the_promise_for_any_option_value(served, tmp_path,
                                                                        capsys):
    mission = hundred_item_mission(seed=3)
    files = [str(write_wpl(mission, tmp_path / "m.waypoints")),
             str(write_plan(mission, tmp_path / "m.plan")), str(tmp_path / "none.plan"),
             str(tmp_path), ""]
    (tmp_path / "junk.plan").write_bytes(b"\xff\x00{")
    files.append(str(tmp_path / "junk.plan"))
    connect = st.sampled_from([served, f"tcp:{LOCALHOST}:9", "nonsense", "tcp:", "udp:x:1",
                               f"tcp:{LOCALHOST}:99999", "", f"serial:{tmp_path}/none"])
    # a vehicle that answers at once, or none (refused at once): --timeout may be anything
    timeout = st.one_of(NUMBER, st.just("5"))

    @HALF
    @given(st.sampled_from(["upload", "download", "diff"]), st.sampled_from(files), connect,
           st.lists(timeout, max_size=1))
    def check(command, file, conn, t):
        argv = [command] + ([file] if command != "download" else [])
        argv += ["--connect", conn, *(["--timeout", t[0]] if t else [])]
        if command == "download":
            argv += ["--out", file or str(tmp_path / "back.plan")]
        _promise(capsys, _exit_code(argv))

    check()
    # the vehicle still takes a valid upload, and holds what was sent
    assert main(["upload", files[0], "--connect", served]) == 0
    assert main(["diff", files[0], "--connect", served]) == 0


@pytest.mark.parametrize(("option", "value", "says"), [
    ("--height", "1e308", "--height = 1e+308 is not allowed; allowed: 1 to 10000 m"),
    ("--speed", "nan", "--speed = nan is not allowed; allowed: 0.1 to 1000 m/s"),
    ("--rate", "0", "--rate = 0 is not allowed; allowed: 0.1 to 1000 Hz"),
])
def test_serve_refuses_what_no_message_can_carry(option, value, says, capsys):
    # found by the fuzzer: --height 1e308 overflowed VFR_HUD's float in the serving loop
    argv = ["serve", option, value, "--connect", f"udpout:{LOCALHOST}:{_free_port()}",
            "--duration", "0.3"]
    assert _exit_code(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and says in err, err
