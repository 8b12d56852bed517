"""The simulator's truth stream: the TRUE plant state at every state sent to the controller.

`rctfc sim --truth PATH` writes one CSV row per control step (sim time and the plant's real position,
velocity and attitude, before any sensor model), so that a flight's tracking error can be measured
against the truth beside the controller's measured error (`rctfc fly` does: run.json
`summary.tracking_true`)."""

from __future__ import annotations

from pathlib import Path

TRUTH_COLUMNS = ("t_s", "x_m", "y_m", "z_m", "vx_m_s", "vy_m_s", "vz_m_s", "qw", "qx", "qy", "qz")
_ROW = ",".join(["%.9g"] * len(TRUTH_COLUMNS)) + "\n"
FLUSH_ROWS = 2000


class TruthLog:
    """Buffered CSV of the true state (NED m, m/s; quaternion body->NED [w, x, y, z]) in sim seconds."""

    def __init__(self, path: str | Path) -> None:
        self._file = open(path, "w")
        self._file.write(",".join(TRUTH_COLUMNS) + "\n")
        self._rows: list[str] = []

    def add(self, t_s: float, plant) -> None:  # noqa: ANN001 (sim.plant.Plant)
        self._rows.append(_ROW % (t_s, *plant.pos, *plant.vel, *plant.quat))
        if len(self._rows) >= FLUSH_ROWS:
            self.flush()

    def flush(self) -> None:
        self._file.write("".join(self._rows))
        self._rows.clear()
        self._file.flush()

    def close(self) -> None:
        if not self._file.closed:
            self.flush()
            self._file.close()
