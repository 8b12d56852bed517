"""Rich rendering of a TelemetryModel: `render(model)` returns a renderable (reads the model only).

Two columns of panels when the console is at least WIDE_COLUMNS wide, one column otherwise. Data
older than the model's stale_s is flagged STALE in the panel title and on its first line, and the
old values are dimmed.
"""

from __future__ import annotations

import math

from rich.console import Console, ConsoleOptions, Group, RenderResult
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


def render(model: TelemetryModel, title: str = "rctfc dash", compact: bool = False) -> DashboardView:
    """The whole dashboard for the model's current state (at model.now_s). compact: message rates on a
    few wrapped lines instead of a table, and fewer STATUSTEXT lines (for short terminals)."""
    return DashboardView(model, title, compact)


class DashboardView:
    def __init__(self, model: TelemetryModel, title: str, compact: bool = False) -> None:
        self.model = model
        self.title = title
        self.compact = compact

    def __rich_console__(self, console: Console, options: ConsoleOptions) -> RenderResult:
        m = self.model
        ascii_only = options.ascii_only
        tracking, attitude = tracking_panel(m, ascii_only), attitude_panel(m)
        rotors, link = rotors_panel(m, ascii_only), link_panel(m, self.compact)
        messages = messages_panel(m, 3 if self.compact else 5)
        yield header(m, self.title)
        if options.max_width >= WIDE_COLUMNS:  # two independent columns
            grid = Table.grid(expand=True, padding=(0, 1))
            grid.add_column(ratio=1)
            grid.add_column(ratio=1)
            grid.add_row(Group(tracking, rotors, messages), Group(attitude, link))
            yield grid
        else:
            yield from (tracking, attitude, rotors, link, messages)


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
    if tr.n:
        parts.append(Text(f"statistics over {tr.n} samples since t = {tr.since_t_s:.2f} s", style="dim"))
    return Panel(Group(*parts), title=_stale_title(m, "Tracking (m, m/s, NED)", tr.rx_s), title_align="left")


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


def rotors_panel(m: TelemetryModel, ascii_only: bool = False) -> Panel:
    ro = m.rotors
    stale = m.is_stale(ro.rx_s)
    tab = _table()
    for justify in ("left", "left", "right", "right", "left"):
        tab.add_column(justify=justify, no_wrap=True)
    controls = ro.controls or ()
    disarmed = m.vehicle.heartbeat_rx_s is not None and not m.vehicle.armed
    for i, name in enumerate(ROTOR_NAMES):
        if i < len(controls):
            c = controls[i]
            flag = "" if disarmed else ro.flags[i]
            style = "dim" if stale or disarmed else ("bold red" if flag else "green")
            w = math.sqrt(max(0.0, c)) * m.w_max_rad_s if math.isfinite(c) else float("nan")
            _row(tab, f"{i + 1} {name}", Text(bar(c, 20, ascii_only), style=style), _f(c, "6.3f"),
                        f"{_f(w, '5.0f')} rad/s", Text(f"SAT {flag}" if flag else "", style=style))
        else:
            _row(tab, f"{i + 1} {name}", bar(0.0, 20, ascii_only), "-", "", "")
    parts: list = []
    line = _stale_line(m, "ACTUATOR_CONTROL_TARGET", ro.rx_s)
    if line is not None:
        parts.append(line)
    parts.append(tab)
    if disarmed:
        parts.append(Text("disarmed: rotors stopped", style="dim"))
    if ro.samples:
        pct = 100.0 * ro.saturated_samples / ro.samples
        per = " ".join(f"{100.0 * k / ro.samples:.1f}" for k in ro.rotor_sat)
        parts.append(Text(f"saturated {pct:.1f} % of {ro.samples} ({per}), floor {m.rotor_floor:.4f}",
                          style="dim"))
    return Panel(Group(*parts), title=_stale_title(m, "Rotors (command c in [0, 1])", ro.rx_s),
                 title_align="left")


def link_panel(m: TelemetryModel, compact: bool = False) -> Panel:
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
    senders = _table("sender", "type", "rx", "lost", "loss%", "late", "dup", "rst")
    senders.columns[1].overflow = "ellipsis"
    for col in senders.columns[2:]:
        col.min_width = len(str(col.header))
    for (sysid, compid), s in sorted(m.streams.items()):
        sq = s.seq
        _row(senders, f"{sysid}/{compid}", MAV_TYPES.get(s.mav_type, "?") if s.mav_type is not None else "?",
             str(sq.received), str(sq.lost), "frozen" if sq.frozen else f"{100.0 * sq.loss_ratio():.2f}",
             str(sq.late), str(sq.duplicates), str(sq.restarts),
             style="dim" if m.is_stale(s.last_rx_s) else ("red" if sq.lost else ""))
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
