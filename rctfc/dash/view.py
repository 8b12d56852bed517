"""Rich rendering of a TelemetryModel: `render(model)` returns a renderable (reads the model only).

With a height (a live terminal), the dashboard fits it by priority: the status header and alarms first,
then the latest messages, rotors 1-4, the link, mission progress and loop health, tracking, attitude and
the top-down track; each topic takes its smallest form first, and the room left over upgrades topics,
in the same order, to fuller forms (the larger the terminal, the more it shows). Without a height
(snapshots, pipes) every topic is shown in full. Two columns of panels when the console is at least
WIDE_COLUMNS wide, one otherwise. Numbers are never cut: bars and tables shrink with the width instead.
Data older than the model's stale_s is flagged STALE in the panel title and on its first line.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

from rich.console import Console, ConsoleOptions, Group, RenderableType, RenderResult
from rich.panel import Panel
from rich.table import Table
from rich.text import Text

from rctfc.dash.model import TelemetryModel
from rctfc.dash.records import LANDED_STATES, MAV_AUTOPILOTS, MAV_STATES, MAV_TYPES, SEVERITY

WIDE_COLUMNS = 120
ROTOR_NAMES = ("front", "left", "back", "right")  # "+" layout, rotors 1..4
SPARK = "▁▂▃▄▅▆▇█"
SPARK_ASCII = "_.-=+*#@"
DEG = 180.0 / math.pi


def render(model: TelemetryModel, title: str = "rctfc dash", compact: bool = False,
           height: int | None = None) -> DashboardView:
    """The whole dashboard for the model's current state (at model.now_s). height: fit that many lines
    (by priority, see the module docstring); None shows everything. compact (without height): message
    rates on a few wrapped lines instead of a table, and fewer STATUSTEXT lines."""
    return DashboardView(model, title, compact, height)


@dataclass
class Topic:
    """One thing the dashboard shows, in forms from smallest to fullest: form(width) -> renderable."""

    name: str
    priority: int  # 0 first
    forms: list[Callable[[int], RenderableType]]


class DashboardView:
    def __init__(self, model: TelemetryModel, title: str, compact: bool = False, height: int | None = None) -> None:
        self.model = model
        self.title = title
        self.compact = compact
        self.height = height

    def topics(self, ascii_only: bool) -> dict[str, Topic]:
        m = self.model
        n_msgs = len(m.vehicle.statustexts)
        msg_forms = [lambda w: messages_line(m)] if n_msgs else []
        msg_forms += [lambda w: messages_panel(m, 3), lambda w: messages_panel(m, 5)]
        link_forms = [lambda w: link_line(m), lambda w: link_panel(m, True, w)]
        if not self.compact or self.height is not None:
            link_forms.append(lambda w: link_panel(m, False, w))
        return {t.name: t for t in (
            Topic("messages", 1 if n_msgs else 8, msg_forms),
            Topic("rotors", 2, [lambda w: rotors_panel(m, ascii_only, w, compact=True),
                                lambda w: rotors_panel(m, ascii_only, w)]),
            Topic("link", 3, link_forms),
            Topic("flight", 4, [lambda w: flight_line(m), lambda w: flight_panel(m, ascii_only, w)]),
            Topic("tracking", 5, [lambda w: tracking_lines(m), lambda w: tracking_panel(m, ascii_only)]),
            Topic("attitude", 6, [lambda w: attitude_line(m), lambda w: attitude_panel(m)]),
            Topic("track", 7, [lambda w, h=h: track_panel(m, w, h, ascii_only) for h in (7, 13, 21)]),
        )}

    def __rich_console__(self, console: Console, options: ConsoleOptions) -> RenderResult:
        m = self.model
        width = options.max_width
        topics = self.topics(options.ascii_only)
        head = header(m, self.title)
        if width >= WIDE_COLUMNS:
            columns = [["tracking", "flight", "rotors", "messages"], ["attitude", "track", "link"]]
            col_w = (width - 1) // 2
        else:
            columns = [["messages", "flight", "tracking", "attitude", "rotors", "link", "track"]]
            col_w = width
        if self.height is None:  # everything in full; compact trims the link and the messages
            chosen = {name: t.forms[-1] for name, t in topics.items()}
            chosen["track"] = topics["track"].forms[1]
            if self.compact:
                chosen["link"] = topics["link"].forms[1]
                chosen["messages"] = topics["messages"].forms[-2]
        else:
            budget = self.height - _height(console, options, head, width)
            chosen = {}
            for col in columns:
                chosen.update(_fit([topics[n] for n in col], budget, console, options, col_w))
        yield head
        rendered = [[chosen[n](col_w) for n in col if n in chosen] for col in columns]
        if len(columns) == 2:
            grid = Table.grid(expand=True, padding=(0, 1))
            grid.add_column(ratio=1)
            grid.add_column(ratio=1)
            grid.add_row(Group(*rendered[0]), Group(*rendered[1]))
            yield grid
        else:
            yield from rendered[0]


def _height(console: Console, options: ConsoleOptions, renderable: RenderableType, width: int) -> int:
    return len(console.render_lines(renderable, options.update(width=width, height=None), pad=False))


def _fit(topics: list[Topic], budget: int, console: Console, options: ConsoleOptions,
         width: int) -> dict[str, Callable[[int], RenderableType]]:
    """The form of each topic for a column of `budget` lines: smallest forms by priority while they fit,
    then upgrades by priority into the room left."""
    sizes = {t.name: [_height(console, options, f(width), width) for f in t.forms] for t in topics}
    pick: dict[str, int] = {}
    used = 0
    order = sorted(topics, key=lambda t: t.priority)
    for t in order:
        h = sizes[t.name][0]
        if used + h <= budget:
            pick[t.name] = 0
            used += h
    for t in order:
        if t.name not in pick:
            continue
        for k in range(len(t.forms) - 1, pick[t.name], -1):
            extra = sizes[t.name][k] - sizes[t.name][pick[t.name]]
            if used + extra <= budget:
                pick[t.name] = k
                used += extra
                break
    return {t.name: t.forms[pick[t.name]] for t in topics if t.name in pick}


# ---- helpers -----------------------------------------------------------------------------------------
def _f(x: float | None, fmt: str = "+8.3f") -> str:
    if x is None or not math.isfinite(x):
        return "-".rjust(8)
    return format(x, fmt)


def _age(model: TelemetryModel, rx_s: float | None) -> str:
    a = model.age(rx_s)
    return "never" if a is None else f"{a:.1f} s ago"


def _stale_title(model: TelemetryModel, name: str, rx_s: float | None) -> Text:
    t = Text(name, style="bold")
    if rx_s is None:
        t.append("  NO DATA", style="yellow")
    elif model.is_stale(rx_s):
        t.append(f"  STALE {model.age(rx_s):.1f} s", style="bold red")
    return t


def _stale_line(model: TelemetryModel, what: str, rx_s: float | None) -> Text | None:
    if rx_s is None:
        return Text(f"no {what} received yet", style="yellow")
    if model.is_stale(rx_s):
        return Text(f"STALE: no {what} for {model.age(rx_s):.1f} s (values below are old)", style="bold red")
    return None


def _table(*headers: str) -> Table:
    """Borderless table; the first column is left-aligned labels, the others right-aligned numbers."""
    t = Table(box=None, pad_edge=False, padding=(0, 1), show_header=bool(headers), header_style="bold")
    for i, h in enumerate(headers):
        t.add_column(h, justify="left" if i == 0 else "right", no_wrap=True)
    return t


def _row(tab: Table, label: str, *cells: str | Text, style: str = "") -> None:
    """Add a row; plain strings are shown literally (never parsed as rich markup)."""
    tab.add_row(*(Text(c) if isinstance(c, str) else c for c in (label, *cells)), style=style)


def sparkline(values: list[float | None], ascii_only: bool = False) -> str:
    """One character per value, scaled from 0 to the largest value; None is a blank."""
    chars = SPARK_ASCII if ascii_only else SPARK
    top = max((v for v in values if v is not None), default=0.0)
    out = []
    for v in values:
        if v is None:
            out.append(" ")
        else:
            k = int(v / top * (len(chars) - 1) + 0.5) if top > 0 else 0
            out.append(chars[min(len(chars) - 1, max(0, k))])
    return "".join(out)


def bar(value: float, width: int = 20, ascii_only: bool = False) -> str:
    """Horizontal bar for value in [0, 1]."""
    full, empty = ("#", "-") if ascii_only else ("█", "░")
    v = min(1.0, max(0.0, value)) if math.isfinite(value) else 0.0
    n = int(round(v * width))
    return full * n + empty * (width - n)


# ---- panels ------------------------------------------------------------------------------------------
def header(m: TelemetryModel, title: str) -> Text:
    v = m.vehicle
    t = Text()
    t.append(f"{title}  ", style="bold")
    state = m.link_state
    if state == "OK":
        t.append("LINK OK", style="bold green")
    elif state == "STALE":
        t.append(f"LINK STALE: no message for {m.age(m.link.last_rx_s):.1f} s", style="bold white on red")
    else:
        t.append("NO DATA: waiting for MAVLink messages", style="bold yellow")
    t.append("\n")
    if v.sysid is None:
        t.append("vehicle ? (no vehicle HEARTBEAT yet)", style="yellow")
    else:
        t.append(f"vehicle {v.sysid}/{v.compid if v.compid is not None else '?'} ")
        t.append(f"{MAV_TYPES.get(v.mav_type, v.mav_type) if v.mav_type is not None else '?'} ")
        t.append(f"{MAV_AUTOPILOTS.get(v.autopilot, v.autopilot) if v.autopilot is not None else '?'}")
    if v.heartbeat_rx_s is not None:
        t.append("  ")
        t.append("ARMED" if v.armed else "DISARMED", style="bold red" if v.armed else "bold green")
        t.append("  mode ")
        t.append(v.mode, style="bold cyan")
        t.append(f" (main {(v.custom_mode >> 16) & 0xFF} sub {(v.custom_mode >> 24) & 0xFF})")
    if m.controller_output is not None:
        t.append("  controller output ")
        t.append(m.controller_output, style="bold")
    t.append("\n")
    status = MAV_STATES.get(v.system_status, str(v.system_status)) if v.system_status is not None else "?"
    t.append(f"status {status}", style="bold red" if v.failsafe else "")
    if v.landed_state is not None:
        t.append(f" {LANDED_STATES.get(v.landed_state, v.landed_state)}")
    if v.time_boot_s is not None:
        t.append(f"  time {v.time_boot_s:.3f} s")
        rtf = m.realtime_factor()
        if rtf is not None:
            t.append(f" (x{rtf:.2f} real time)")
    else:
        t.append("  time ?")
    t.append(f"  heartbeat {_age(m, v.heartbeat_rx_s)}",
             style="red" if v.sysid is not None and m.is_stale(v.heartbeat_rx_s) else "")
    if v.time_resets:
        t.append(f"  new runs {v.time_resets}")
    if v.failsafe or v.failsafe_text:
        t.append("\nFAILSAFE", style="bold white on red")
        if v.failsafe_text:
            t.append(f": {v.failsafe_text}", style="bold red")
    return t


def tracking_panel(m: TelemetryModel, ascii_only: bool = False) -> Panel:
    tr = m.tracking
    dim = "dim" if m.is_stale(tr.rx_s) else ""
    tab = _table(" ", "x", "y", "z", "|e|")
    _row(tab, "pos", *(_f(c) for c in tr.pos or (None,) * 3), "", style=dim)
    _row(tab, "vel", *(_f(c) for c in tr.vel or (None,) * 3), "", style=dim)
    ref_dim = "dim" if m.is_stale(tr.ref_rx_s) else ""
    _row(tab, "ref", *(_f(c) for c in tr.ref_pos or (None,) * 3), "", style=ref_dim)
    if tr.err is not None:
        _row(tab, "err", *(_f(c) for c in tr.err), _f(tr.err_norm, "8.3f"), style=dim or "bold")
    else:
        _row(tab, "err", *(["-".rjust(8)] * 4), style=dim)
    rms = tr.rms()
    _row(tab, "rms", *(_f(c, "8.3f") for c in rms or (None,) * 3), _f(tr.rms_norm(), "8.3f"))
    mx = tr.max_abs if tr.n else (None,) * 3
    _row(tab, "max", *(_f(c, "8.3f") for c in mx), _f(tr.max_norm if tr.n else None, "8.3f"))
    parts: list = []
    line = _stale_line(m, "LOCAL_POSITION_NED", tr.rx_s)
    if line is not None:
        parts.append(line)
    if tr.ref_rx_s is None:
        parts.append(Text("no reference (POSITION_TARGET_LOCAL_NED) yet: no error", style="yellow"))
    parts.append(tab)
    hist = m.error_history()
    top = max((x for x in hist if x is not None), default=0.0)
    spark = Text(f"|e| {m.bin_s * m.history_bins:.0f} s ")
    spark.append(sparkline(hist, ascii_only).rjust(m.history_bins), style="cyan")
    spark.append(f" max {top:.3f} m")
    parts.append(spark)
    parts.append(Text(stats_window(m), style="dim"))
    return Panel(Group(*parts), title=_stale_title(m, "Tracking (m, m/s, NED)", tr.rx_s), title_align="left")


def stats_window(m: TelemetryModel) -> str:
    """Which samples the RMS and max cover: the mission's metrics window when the controller says it."""
    tr, mi = m.tracking, m.mission
    if mi.window() is not None:
        return (f"rms/max over the mission window t = {mi.metrics_from_s:.2f} .. {mi.duration_s:.2f} s "
                f"(metrics_from_s .. end, as the flight summary): {tr.n} samples")
    if tr.n:
        return f"rms/max over all {tr.n} samples since vehicle t = {tr.since_t_s:.2f} s (no mission window)"
    return "rms/max: no samples yet"


def attitude_panel(m: TelemetryModel) -> Panel:
    a = m.attitude
    dim = "dim" if m.is_stale(a.rx_s) else ""
    tab = _table()
    for _ in range(5):
        tab.add_column(justify="right", no_wrap=True)
    tab.columns[0].justify = "left"
    q = a.q or (None,) * 4
    _row(tab, "q wxyz", *(_f(c, "+8.4f") for c in q), style=dim)
    e = a.euler_rad
    _row(tab, "rpy deg", *(_f(c * DEG if e else None, "+8.2f") for c in (e or (0, 0, 0))), "",
                style=dim)
    w = a.rates_rad_s
    _row(tab, "pqr deg/s", *(_f(c * DEG if w else None, "+8.2f") for c in (w or (0, 0, 0))), "", style=dim)
    if a.q_ref is not None:
        err = a.error_angle_rad()
        _row(tab, "q ref", *(_f(c, "+8.4f") for c in a.q_ref),
                    style="dim" if m.is_stale(a.ref_rx_s) else "")
        _row(tab, "err deg", _f(err * DEG if err is not None else None, "8.2f"), "", "", "")
    parts: list = []
    line = _stale_line(m, "ATTITUDE_QUATERNION", a.rx_s)
    if line is not None:
        parts.append(line)
    parts.append(tab)
    if a.source:
        parts.append(Text(f"from {a.source}", style="dim"))
    return Panel(Group(*parts), title=_stale_title(m, "Attitude", a.rx_s), title_align="left")


def rotors_panel(m: TelemetryModel, ascii_only: bool = False, width: int = 80, compact: bool = False) -> Panel:
    """Rotors 1-4: bar, command, speed, saturation flag. Disarmed, the rotors are stopped whatever was last
    commanded: empty bars, 0 and "stopped" (the last command is named, not drawn)."""
    ro = m.rotors
    stale = m.is_stale(ro.rx_s)
    bar_w = max(6, min(20, width - 46))
    tab = _table()
    for justify in ("left", "left", "right", "right", "left"):
        tab.add_column(justify=justify, no_wrap=True)
    controls = ro.controls or ()
    disarmed = m.vehicle.heartbeat_rx_s is not None and not m.vehicle.armed
    for i, name in enumerate(ROTOR_NAMES):
        if disarmed:
            _row(tab, f"{i + 1} {name}", Text(bar(0.0, bar_w, ascii_only), style="dim"), " 0.000", "    0 rad/s",
                 Text("stopped", style="dim"))
        elif i < len(controls):
            c = controls[i]
            flag = ro.flags[i]
            style = "dim" if stale else ("bold red" if flag else "green")
            w = math.sqrt(max(0.0, c)) * m.w_max_rad_s if math.isfinite(c) else float("nan")
            _row(tab, f"{i + 1} {name}", Text(bar(c, bar_w, ascii_only), style=style), _f(c, "6.3f"),
                 f"{_f(w, '5.0f')} rad/s", Text(f"SAT {flag}" if flag else "", style=style))
        else:
            _row(tab, f"{i + 1} {name}", bar(0.0, bar_w, ascii_only), "     -", "", "")
    parts: list = []
    line = _stale_line(m, "ACTUATOR_CONTROL_TARGET", ro.rx_s)
    if line is not None and not compact:
        parts.append(line)
    parts.append(tab)
    if disarmed and not compact:
        last = " ".join(f"{c:.3f}" for c in controls) if controls else "none"
        parts.append(Text(f"disarmed: rotors stopped (last command {last} not applied)", style="dim"))
    if ro.samples and not compact:
        pct = 100.0 * ro.saturated_samples / ro.samples
        per = " ".join(f"{100.0 * k / ro.samples:.1f}" for k in ro.rotor_sat)
        parts.append(Text(f"saturated {pct:.1f} % of {ro.samples} armed samples ({per}), floor {m.rotor_floor:.4f}",
                          style="dim"))
    title = _stale_title(m, "Rotors (command c in [0, 1])", ro.rx_s)
    return _section(title, Group(*parts)) if compact else Panel(Group(*parts), title=title, title_align="left")


def _section(title: Text | str, body: RenderableType) -> Group:
    """A compact section: one title line, no border (short terminals)."""
    t = Text(title, style="bold") if isinstance(title, str) else title
    return Group(Text.assemble("── ", t), body)


def link_line(m: TelemetryModel) -> Text:
    """The link in one line: state, message rate, loss, bad data."""
    lk = m.link
    state = m.link_state
    t = Text("link ", style="bold")
    t.append(state, style={"OK": "bold green", "STALE": "bold white on red"}.get(state, "bold yellow"))
    lost, received = m.total_loss()
    ratio = 100.0 * lost / (lost + received) if lost + received else 0.0
    bad = lk.bad_crc + lk.bad_prefix + lk.truncated + lk.bad_other
    t.append(f"  {sum(m.rates().values()):.0f} msg/s  loss {ratio:.2f} %  bad {bad}  "
             f"heartbeat {_age(m, m.vehicle.heartbeat_rx_s)}")
    return t


def link_panel(m: TelemetryModel, compact: bool = False, width: int = 120) -> Panel:
    lk = m.link
    parts: list = []
    state = m.link_state
    st = Text("state ")
    st.append(state, style={"OK": "bold green", "STALE": "bold white on red"}.get(state, "bold yellow"))
    st.append(f"   last message {_age(m, lk.last_rx_s)}   heartbeat {_age(m, m.vehicle.heartbeat_rx_s)}")
    parts.append(st)
    if lk.timesync_rtt_s is not None:
        parts.append(Text(f"timesync rtt {lk.timesync_rtt_s * 1e3:.2f} ms ({_age(m, lk.timesync_rx_s)})"))
    rates = m.rates()
    lost, received = m.total_loss()
    ratio = 100.0 * lost / (lost + received) if lost + received else 0.0
    parts.append(Text(f"rx {lk.messages} msgs ({sum(rates.values()):.0f}/s), {lk.bytes} B, {lk.datagrams} "
                      f"datagrams, {lk.unknown} unknown"))
    vs = m.vehicle_stream()
    # The vehicle's own stream is the link figure; forwarded senders (e.g. the controller's messages
    # relayed by the simulator) may be a subset of what they send, so their gaps are shown apart.
    loss = Text("loss ")
    if vs is not None:
        loss.append(f"vehicle {vs.sysid}/{vs.compid}: ")
        if vs.seq.frozen:
            loss.append("seq does not increment: loss unknown", style="bold yellow")
        else:
            loss.append(f"{vs.seq.lost} ({100.0 * vs.seq.loss_ratio():.2f} %)", style="red" if vs.seq.lost else "")
        loss.append("   ")
    loss.append(f"all senders {lost}/{lost + received} ({ratio:.2f} %)", style="yellow" if lost else "")
    parts.append(loss)
    anybad = lk.bad_crc or lk.bad_prefix or lk.truncated or lk.bad_other
    parts.append(Text(f"bad: crc {lk.bad_crc} garbage {lk.bad_prefix} truncated {lk.truncated} other "
                      f"{lk.bad_other} ({lk.bad_datagrams} datagrams)", style="yellow" if anybad else ""))
    if lk.link_errors:
        parts.append(Text(f"link errors {lk.link_errors}: {lk.last_error}", style="red"))
    with_type = width >= 76  # numbers never cut: the sender type goes first when the column is narrow
    senders = _table("sender", *(["type"] if with_type else []), "rx", "lost", "loss%", "late", "dup", "rst")
    for col in senders.columns[2 if with_type else 1:]:
        col.min_width = len(str(col.header))
    for (sysid, compid), st in sorted(m.streams.items()):
        sq = st.seq
        kind = [MAV_TYPES.get(st.mav_type, "?") if st.mav_type is not None else "?"] if with_type else []
        _row(senders, f"{sysid}/{compid}", *kind,
             str(sq.received), str(sq.lost), "frozen" if sq.frozen else f"{100.0 * sq.loss_ratio():.2f}",
             str(sq.late), str(sq.duplicates), str(sq.restarts),
             style="dim" if m.is_stale(st.last_rx_s) else ("red" if sq.lost else ""))
    parts.append(senders)
    if compact:
        parts.append(Text("rates /s: " + "  ".join(f"{t}={rates[t]:.1f}" for t in sorted(rates))))
    else:
        rt = _table("message", "rate /s", "count")
        for mtype in sorted(rates):
            _row(rt, mtype, f"{rates[mtype]:.1f}", str(m.counts.get(mtype, 0)))
        parts.append(rt)
    return Panel(Group(*parts), title=_stale_title(m, "Link", lk.last_rx_s), title_align="left")


def messages_panel(m: TelemetryModel, last: int = 5) -> Panel:
    texts = list(m.vehicle.statustexts)[-last:]
    if not texts:
        body: Text | Group = Text("no STATUSTEXT yet", style="dim")
    else:
        lines = []
        for rx_s, t_boot, sev, text in texts:
            sev_name = SEVERITY[sev] if 0 <= sev < len(SEVERITY) else str(sev)
            when = f"t {t_boot:9.3f} s" if t_boot is not None else f"{m.age(rx_s):.1f} s ago"
            style = "bold red" if sev <= 2 else "yellow" if sev <= 4 else ""
            lines.append(Text(f"{when}  {sev_name:<9} {text}", style=style))
        body = Group(*lines)
    return Panel(body, title=Text("Messages (STATUSTEXT)", style="bold"), title_align="left")


def messages_line(m: TelemetryModel) -> Text:
    """The newest STATUSTEXT in one line (alarms first: a crash or failsafe stays visible)."""
    rx_s, t_boot, sev, text = m.vehicle.statustexts[-1]
    sev_name = SEVERITY[sev] if 0 <= sev < len(SEVERITY) else str(sev)
    when = f"t {t_boot:.3f} s" if t_boot is not None else f"{m.age(rx_s):.1f} s ago"
    return Text(f"msg {when} {sev_name} {text}", style="bold red" if sev <= 2 else "yellow" if sev <= 4 else "")


def _progress(m: TelemetryModel, width: int, ascii_only: bool) -> Text:
    mi = m.mission
    t = Text("mission ", style="bold")
    if mi.t_s is None or not mi.duration_s:
        t.append("no progress from the controller", style="dim")
        return t
    frac = min(1.0, max(0.0, mi.t_s / mi.duration_s))
    t.append(f"{mi.t_s:7.2f} / {mi.duration_s:.2f} s ")
    t.append(bar(frac, max(5, min(30, width - 40)), ascii_only), style="cyan")
    t.append(f" {100.0 * frac:3.0f} %")
    if m.is_stale(mi.rx_s):
        t.append(f"  STALE {m.age(mi.rx_s):.1f} s", style="bold red")
    return t


def _health(m: TelemetryModel) -> Text:
    lp = m.loop
    t = Text("loop ", style="bold")
    t.append(f"{lp.rate_hz:.0f} cycles/s" if lp.rate_hz is not None else "? cycles/s")
    t.append(f"  slow {lp.slow_cycles if lp.slow_cycles is not None else '?'}",
             style="yellow" if lp.slow_cycles else "")
    age = m.age(m.tracking.rx_s)
    t.append(f"  telemetry age {age:.2f} s" if age is not None else "  telemetry age ?",
             style="red" if m.is_stale(m.tracking.rx_s) else "")
    return t


def flight_line(m: TelemetryModel) -> Text:
    """Mission progress and loop health in one line."""
    mi, lp = m.mission, m.loop
    t = Text("mission ", style="bold")
    t.append(f"{mi.t_s:.1f}/{mi.duration_s:.1f} s" if mi.t_s is not None and mi.duration_s else "?")
    t.append("  loop ", style="bold")
    t.append(f"{lp.rate_hz:.0f}/s slow {lp.slow_cycles}" if lp.rate_hz is not None else "?")
    age = m.age(m.tracking.rx_s)
    t.append(f"  tlm age {age:.2f} s" if age is not None else "  tlm age ?")
    return t


def flight_panel(m: TelemetryModel, ascii_only: bool = False, width: int = 80) -> Panel:
    """Mission progress, the controller's loop health, and whatever else components publish as
    NAMED_VALUE_FLOAT (model.named: e.g. link counters, late steps, round trips)."""
    parts: list = [_progress(m, width - 4, ascii_only), _health(m)]
    if m.named:
        parts.append(Text("  ".join(f"{k} {v:g}" for k, (v, _, _) in sorted(m.named.items())), style="dim"))
    return Panel(Group(*parts), title=Text("Mission and loop", style="bold"), title_align="left")


def tracking_lines(m: TelemetryModel) -> Text:
    """Error now and RMS over the statistics window, two lines."""
    tr = m.tracking
    err = "  ".join(_f(c, "+.3f") for c in tr.err) if tr.err is not None else "-"
    rms = tr.rms()
    t = Text("error ", style="bold")
    t.append(f"x y z {err} m  |e| {_f(tr.err_norm, '.3f')} m\n")
    t.append("rms   ", style="bold")
    t.append(f"x y z {'  '.join(_f(c, '.3f') for c in rms) if rms else '-'} m  (mission window)"
             if m.mission.window() is not None else
             f"x y z {'  '.join(_f(c, '.3f') for c in rms) if rms else '-'} m  (all samples)")
    return t


def attitude_line(m: TelemetryModel) -> Text:
    a = m.attitude
    e = a.euler_rad
    t = Text("attitude ", style="bold")
    t.append("rpy " + (" ".join(_f(c * DEG, "+.1f") for c in e) + " deg" if e else "?"))
    err = a.error_angle_rad() if a.q_ref is not None else None
    t.append(f"  error {err * DEG:.2f} deg" if err is not None else "  no setpoint (ATTITUDE_TARGET)")
    return t


def track_panel(m: TelemetryModel, width: int, rows: int, ascii_only: bool = False) -> Panel:
    """A top-down N-E view of the track (north up, east right): the reference and the flown path of the
    last points, the vehicle now. A terminal cell is about twice as tall as wide: one row spans two
    columns' worth of metres, so circles stay round."""
    cols = max(10, width - 4)
    pts = list(m.track)
    grid = [[" "] * cols for _ in range(rows)]
    body: list = []
    if not pts:
        body.append(Text("no track yet (needs LOCAL_POSITION_NED and a reference)", style="dim"))
    else:
        ns = [p[0] for p in pts] + [p[2] for p in pts]
        es = [p[1] for p in pts] + [p[3] for p in pts]
        n_mid, e_mid = (max(ns) + min(ns)) / 2, (max(es) + min(es)) / 2
        span = max((max(es) - min(es)) / (cols - 1), 2.0 * (max(ns) - min(ns)) / (rows - 1), 1e-3)

        def cell(n: float, e: float) -> tuple[int, int]:
            c = int(round((cols - 1) / 2 + (e - e_mid) / span))
            r = int(round((rows - 1) / 2 - (n - n_mid) / (2.0 * span)))
            return min(rows - 1, max(0, r)), min(cols - 1, max(0, c))

        ref_ch, path_ch, now_ch = (".", "o", "@") if ascii_only else ("·", "•", "@")
        for p in pts:
            r, c = cell(p[2], p[3])
            grid[r][c] = ref_ch
        for p in pts:
            r, c = cell(p[0], p[1])
            grid[r][c] = path_ch
        r, c = cell(pts[-1][0], pts[-1][1])
        grid[r][c] = now_ch
        for row in grid:
            body.append(Text("".join(row), style="cyan", no_wrap=True, overflow="crop"))
        body.append(Text(f"N up, E right; 1 column = {span:.3g} m; {ref_ch} reference, {path_ch} flown, "
                         f"{now_ch} now (last {len(pts) * m.track_dt_s:.0f} s)", style="dim"))
    return Panel(Group(*body), title=Text("Track (top view, NED)", style="bold"), title_align="left")
