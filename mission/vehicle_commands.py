"""``ssm upload``, ``ssm download`` and ``ssm diff``: a vehicle's mission, fence and rally
points against files (wired into ``ssm.cli`` by the CLI).

``ssm upload FILE --connect C`` sends a QGC WPL mission, or a ``.plan`` with its inclusion
fences and rally points, then reads each back and compares it with what was sent up to the
firmware's own rewrites (:mod:`mission.firmware`; ArduPilot's are modelled, others must read
back identical). ``ssm download --connect C --out FILE`` writes what the vehicle holds.
``ssm diff FILE --connect C`` compares the vehicle with a file without changing anything.
Exit codes: 0 identical, 1 different (the differing items are listed), 2 bad input or a
failed transfer (one line).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from mission.firmware import Firmware, stored
from mission.items import GLOBAL_FRAMES, Mission
from mission.protocol import FENCE, MISSION, RALLY, MissionClient, MissionError, Timeouts

EXIT_SAME, EXIT_DIFFERENT, EXIT_USAGE = 0, 1, 2
NAMES = {MISSION: "mission", FENCE: "fence", RALLY: "rally points"}


class TransferError(ValueError):
    """A bad file or a failed transfer; the message is one line."""


def _connection_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--connect", required=True, metavar="CONNECTION",
                   help="MAVLink connection string, e.g. tcp:127.0.0.1:5760 or udpin:127.0.0.1:14550")
    p.add_argument("--timeout", type=float, default=10.0,
                   help="seconds to wait for the vehicle's HEARTBEAT (default 10)")


def add_vehicle_parsers(sub) -> None:
    """Add ``upload``, ``download`` and ``diff`` to the ``ssm`` subparsers ``sub``."""
    up = sub.add_parser(
        "upload", help="send a mission file (and a .plan's fence and rally points) to a vehicle",
        description=__doc__.split("\n\n")[1].replace("\n", " "),
        epilog="Example: ssm upload runs/demo/mission-agent0.plan --connect tcp:127.0.0.1:5760")
    up.add_argument("file", type=Path, metavar="FILE", help=".waypoints (QGC WPL) or .plan")
    _connection_args(up)
    up.set_defaults(func=run_upload)
    down = sub.add_parser(
        "download", help="write a vehicle's mission (and fence and rally points) to a file",
        description="Download the vehicle's mission into FILE (.waypoints or .plan; a .plan "
        "also holds its inclusion fences and rally points).",
        epilog="Example: ssm download --connect tcp:127.0.0.1:5760 --out onboard.plan")
    _connection_args(down)
    down.add_argument("--out", type=Path, required=True, help="the file to write")
    down.set_defaults(func=run_download)
    diff = sub.add_parser(
        "diff", help="compare a vehicle's mission with a file (exit 1 if they differ)",
        description="Compare what the vehicle holds with FILE, up to the firmware's own "
        "rewrites; changes nothing on the vehicle.",
        epilog="Example: ssm diff runs/demo/mission-agent0.waypoints --connect tcp:127.0.0.1:5760")
    diff.add_argument("file", type=Path, metavar="FILE", help=".waypoints (QGC WPL) or .plan")
    _connection_args(diff)
    diff.set_defaults(func=run_diff)


def read_file(path: Path) -> dict[int, Mission]:
    """The missions of a file by MAV_MISSION_TYPE (a WPL holds only the mission)."""
    from mission.build import fence_mission, rally_mission
    from mission.qgc_plan import fence_polygons, mission_from_plan, rally_points, read_plan_document
    from mission.wpl import read_wpl

    if not path.is_file():
        raise TransferError(f"'{path}' is not a file; allowed: a .waypoints or .plan file")
    try:
        if path.suffix == ".plan":
            doc = read_plan_document(path)
            out = {MISSION: mission_from_plan(doc, home_item=True, source=str(path))}
            polygons, rally = fence_polygons(doc), rally_points(doc)
            if polygons:
                out[FENCE] = fence_mission(polygons)
            if rally:
                out[RALLY] = rally_mission(rally)
            return out
        return {MISSION: read_wpl(path)}
    except ValueError as e:
        raise TransferError(str(e).splitlines()[0]) from None


def expected_readback(m: Mission, mission_type: int, firmware: Firmware | None) -> list:
    """What a download should give back after uploading ``m`` (``current`` ignored)."""
    items = [it.with_seq(it.seq, 0) for it in m.items]
    if firmware is Firmware.ARDUPILOT:
        items = [stored(it, mission_type) for it in items]
    return items


def compare(sent: Mission, got: Mission, mission_type: int, firmware: Firmware | None
            ) -> list[str]:
    """One line per difference between what was sent and what the vehicle holds."""
    want = expected_readback(sent, mission_type, firmware)
    have = [it.with_seq(it.seq, 0) for it in got.items]
    start = 1 if mission_type == MISSION and sent.home_item else 0  # item 0: the vehicle's home
    out = []
    if len(want) != len(have):
        out.append(f"{NAMES[mission_type]}: {len(have)} items on the vehicle, {len(want)} in the file")
    for i in range(start, min(len(want), len(have))):
        if want[i] != have[i]:
            out.append(f"{NAMES[mission_type]} item {i}: vehicle {_brief(have[i])}; file "
                       f"{_brief(want[i])}")
    return out


def _brief(it) -> str:
    return (f"MAV_CMD {it.command} frame {it.frame} params {it.param1:g} {it.param2:g} "
            f"{it.param3:g} {it.param4:g} at {it.x:.7f} {it.y:.7f} {it.z:g}")


def _client(args) -> tuple[MissionClient, Firmware | None]:
    try:
        c = MissionClient(args.connect, timeouts=Timeouts(heartbeat_s=args.timeout))
        v = c.connect()
    except (ValueError, MissionError, ConnectionError) as e:
        raise TransferError(str(e)) from None
    fw = {mavlink2.MAV_AUTOPILOT_ARDUPILOTMEGA: Firmware.ARDUPILOT,
          mavlink2.MAV_AUTOPILOT_PX4: Firmware.PX4}.get(v.autopilot)
    return c, fw


def _report(lines: list[str], what: str) -> int:
    if not lines:
        print(f"{what}: the vehicle holds what the file says (up to the firmware's rewrites)")
        return EXIT_SAME
    for line in lines:
        print(line)
    print(f"{what}: {len(lines)} difference(s)")
    return EXIT_DIFFERENT


def _guard(fn, args) -> int:
    try:
        return fn(args)
    except (TransferError, MissionError, ConnectionError, ValueError) as e:
        print(f"ssm {args.command}: error: {e}", file=sys.stderr)
        return EXIT_USAGE


def run_upload(args) -> int:
    return _guard(_upload, args)


def _for_vehicle(missions: dict[int, Mission], fw: Firmware | None) -> dict[int, Mission]:
    """The files' missions as the vehicle keeps them: PX4 has no home item 0 (the file's home
    would become a waypoint it flies), ArduPilot and the others do (as MavlinkVehicle)."""
    m = missions[MISSION]
    if fw is Firmware.PX4 and m.home_item:
        missions = {**missions, MISSION: Mission.from_body(m.body, home=m.home, home_item=False)}
    return missions


def _compare_all(c: MissionClient, missions: dict[int, Mission], fw: Firmware | None
                 ) -> list[str]:
    lines = []
    for mt, m in missions.items():
        got = c.download(home_item=mt == MISSION and m.home_item, mission_type=mt)
        lines += compare(m, got, mt, fw)
    return lines


def _upload(args) -> int:
    missions = read_file(args.file)
    c, fw = _client(args)
    with c:
        missions = _for_vehicle(missions, fw)
        for mt, m in missions.items():
            c.upload(m, mission_type=mt)
            print(f"uploaded {len(m)} {NAMES[mt]} item(s) in {c.upload_attempts} transfer(s)")
        lines = _compare_all(c, missions, fw)
    return _report(lines, f"{args.file} on {args.connect}")


def run_diff(args) -> int:
    return _guard(_diff, args)


def _diff(args) -> int:
    missions = read_file(args.file)
    c, fw = _client(args)
    with c:
        lines = _compare_all(c, _for_vehicle(missions, fw), fw)
    return _report(lines, f"{args.file} against {args.connect}")


def run_download(args) -> int:
    return _guard(_download, args)


def _download(args) -> int:
    from mission.qgc_plan import write_plan
    from mission.wpl import write_wpl

    if args.out.suffix not in (".plan", ".waypoints"):
        raise TransferError(f"--out '{args.out}' is not allowed; allowed: a .plan or "
                            ".waypoints file")
    c, fw = _client(args)
    with c:
        # ArduPilot's item 0 is its home (MAV_FRAME_GLOBAL); PX4 has none to give
        m = c.download(home_item=fw is not Firmware.PX4)
        fence = rally = None
        if args.out.suffix == ".plan":
            fence, rally = _optional(c, FENCE), _optional(c, RALLY)
    if m.home is None:
        m = _with_home(m)
    try:
        if args.out.suffix == ".plan":
            polygons = inclusion_polygons(fence) if fence is not None else []
            points = [(it.x, it.y, it.z) for it in rally.items] if rally else ()
            write_plan(m, args.out, fence_polygons=polygons, rally_points=points)
        else:
            write_wpl(m, args.out)
    except OSError as e:
        raise TransferError(f"--out '{args.out}' cannot be written ({e.strerror})") from None
    print(f"{args.out}: {len(m)} mission item(s)" + (
        f", {len(fence.items)} fence vertex(es)" if fence else "")
        + (f", {len(rally.items)} rally point(s)" if rally else ""))
    return EXIT_SAME


def inclusion_polygons(fence: Mission) -> list[list[tuple[float, float]]]:
    """The inclusion polygons of a downloaded fence: its vertices split by the vertex count
    each carries in param1 (circles, exclusions and return points: a one-line error)."""
    from mission.items import MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION as INCLUSION

    polygons, items = [], list(fence.items)
    while items:
        n = int(items[0].param1)
        if items[0].command != INCLUSION or not 3 <= n <= len(items) or any(
                it.command != INCLUSION or int(it.param1) != n for it in items[:n]):
            raise TransferError(f"fence item {items[0].seq} (MAV_CMD {items[0].command}, "
                                f"param1 {items[0].param1:g}) is not allowed; allowed in a "
                                ".plan: inclusion polygons (MAV_CMD 5001, param1 the vertex count)")
        polygons.append([(it.x, it.y) for it in items[:n]])
        items = items[n:]
    return polygons


def _optional(c: MissionClient, mission_type: int) -> Mission | None:
    """A fence or rally download, or None where the firmware has none (ArduPlane 4.1 fences)."""
    from mission.protocol import MissionRejected

    try:
        return c.download(mission_type=mission_type)
    except MissionRejected:
        return None


def _with_home(m: Mission) -> Mission:
    """A planned home for a vehicle that keeps none in its mission (PX4): the first
    positioned item's place at 0 m (a file needs one; the vehicle's own home is its own)."""
    first = next((it for it in m.items if it.frame in GLOBAL_FRAMES), None)
    home = (first.x, first.y, 0.0) if first is not None else (0.0, 0.0, 0.0)
    return Mission(m.items, home=home, home_item=False)


__all__ = ["add_vehicle_parsers", "compare", "read_file"]
