"""The fuzzers' committed seeds cover the whole protocol, and the app seeds reach what they are
for: replayed natively through test/fuzz/fuzz_app.c with every invariant of its strict build
(build/native/fuzz_app_replay, gcc, no libFuzzer), so a seed that is a finding fails here too."""
import subprocess
from pathlib import Path

import pytest

from marcha.device.codec import FrameDecoder, ProtocolError
from marcha.device.protocol import PROTOCOL

REPO = Path(__file__).resolve().parents[2]
APP = REPO / "test" / "fuzz" / "corpus_app"
LINK = REPO / "test" / "fuzz" / "corpus_link"
N, E, S = PROTOCOL.nack, PROTOCOL.event, PROTOCOL.state


def app_stream(path: Path) -> bytes:
    """The host byte stream of an app seed (fuzz_app.c's input: 2 control bytes, 3 when bit 5 of
    byte 1 wires the e-stop input)."""
    data = path.read_bytes()
    return data[3:] if data[1] & 0x20 else data[2:]


def test_the_app_seeds_send_every_host_message():
    types = set()
    for f in APP.iterdir():
        for item in FrameDecoder().feed(app_stream(f)):
            if not isinstance(item, ProtocolError):
                types.add(item.type)
    h2d = {m.id: m.name for m in PROTOCOL.messages if m.dir == "h2d"}
    missing = sorted(name for i, name in h2d.items() if i not in types)
    assert not missing, f"no app seed sends {missing} (test/fuzz/make_seeds.c, then make fuzz-seeds)"


def test_the_link_seeds_hold_every_message():
    names = {f.name.split("_", 2)[2] for f in LINK.iterdir() if f.name.startswith("good_")}
    missing = sorted(m.name for m in PROTOCOL.messages if m.name not in names)
    assert not missing, f"no link seed of {missing} (test/vectors, make gen, make fuzz-seeds)"


@pytest.fixture(scope="module")
def replay():
    subprocess.run(["make", "-s", "-C", str(REPO), "build/native/fuzz_app_replay"], check=True, capture_output=True)
    files = sorted(APP.iterdir())
    r = subprocess.run([str(REPO / "build" / "native" / "fuzz_app_replay"), *map(str, files)], capture_output=True,
                       text=True, timeout=300)
    assert r.returncode == 0, f"a seed is a finding of the strict harness: {r.stderr[-2000:]}"
    out, cur = {}, None
    for line in r.stdout.splitlines():
        key, _, rest = line.partition(" ")
        if key == "FILE":
            cur = out.setdefault(Path(rest).name, {})
            continue
        if key == "STATES":
            cur["states"] = {s for s in range(32) if int(rest) >> s & 1}
            continue
        d = {}
        for item in rest.split():
            k, v = item.rsplit(":", 1)
            d[k] = int(v)
        cur[key] = d
    return out


def nacks(r, reason):
    return r["NACK"].get(str(N[reason]), 0)


def event(r, code, detail):
    return r["EVENT"].get(f"{E[code]}.{detail}", 0)


def sent(r, name):
    return r["SENT"].get(f"0x{PROTOCOL.by_name[name].id:02X}", 0)


def test_every_seed_replays_without_a_finding(replay):
    assert set(replay) == {f.name for f in APP.iterdir()}
    for name, r in replay.items():
        assert sent(r, "EVENT") >= 1, name          # at least the BOOT event: the firmware ran


def test_the_estop_input_seeds_press_during_a_walk_and_glitch(replay):
    r = replay["estop_input_during_walk"]
    assert S["WALKING"] in r["states"] and S["ESTOP"] in r["states"]
    assert event(r, "ESTOP_INPUT", 1) == 1 and event(r, "ESTOP_INPUT", 0) == 1   # latched, then released
    assert nacks(r, "ESTOP_INPUT") >= 1                                          # CLEAR refused while held
    g = replay["estop_input_glitches"]
    assert event(g, "ESTOP_INPUT", 1) == 0 and S["ESTOP"] not in g["states"]     # shorter than the debounce


def test_the_alarm_seed_is_refused_then_recovered(replay):
    r = replay["servo_alarm_latched_then_recovered"]
    assert nacks(r, "ALARM") == 2                    # PLAN refused, CLEAR refused while overloaded
    assert event(r, "WALK_DONE", 0) == 1             # recovered by CLEAR once it was not: the walk went


def test_the_parameter_seed_stages_commits_and_saves(replay):
    r = replay["params_stage_commit_save"]
    assert sent(r, "PARAMS") == 3 and nacks(r, "PARAM") == 3     # a refused group; two incomplete sets
    assert nacks(r, "STATE") == 2                                # SAVE and COMMIT refused while walking


def test_repeated_commands_are_answered_again_not_done_twice(replay):
    r = replay["retries_and_keepalives"]
    assert nacks(r, "NOT_CONNECTED") == 1            # the keep-alive before the handshake
    assert nacks(r, "STATE") == 0 and nacks(r, "PARAM") == 0      # no repeated PLAN/START/COMMIT done twice
    assert sent(r, "HELLO_REPLY") == 2               # a repeated HELLO is a query: answered afresh
    assert S["WALKING"] in r["states"]
