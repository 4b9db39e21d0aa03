"""Defects through time: trajectories, events and the coarsening law.

Point defects (2-D) and disclination lines (3-D, by their centroids) of consecutive
snapshots are matched by an optimal assignment (scipy's ``linear_sum_assignment``) on
distance (the minimum image in periodic boxes), only defects of the same charge (2-D)
or of the same kind (3-D) and closer than ``max_distance``. What is not matched starts
or ends a trajectory, and becomes an event:

- 2-D: ``"annihilation"`` (a +q and a -q ending together, closer than twice
  ``max_distance``), ``"creation"`` (a +q and a -q starting together), else
  ``"appearance"``/``"disappearance"`` (e.g. through a wall);
- 3-D: ``"collapse"`` (a loop ending), ``"creation"`` (a line starting), and
  ``"shrinkage"`` (a loop losing more than a tenth of its length from one snapshot
  to the next), ``"disappearance"`` (other lines ending).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from .._validation import check_positive, require
from ..field.times import elapsed, time_array
from ..topology.disclinations import DisclinationLines


@dataclass(frozen=True, eq=False)
class Tracks:
    """Trajectories and events of a field's defects. Plain arrays inside; ``table`` and
    ``events`` give pandas DataFrames.

    Attributes
    ----------
    rows : dict of ndarray
        One entry per defect and snapshot: ``trajectory``, ``t``, ``x``, ``y`` (``z``),
        ``charge`` (2-D) or ``kind``, ``length``, ``beta`` (3-D).
    event_rows : dict of ndarray
        ``t``, ``event``, ``x``, ``y`` (``z``), ``trajectories`` (comma-separated ids).
    times : ndarray
        The snapshot times.
    counts : ndarray
        Defects (2-D) or lines (3-D) per snapshot.
    lengths : ndarray or None
        3-D: total line length per snapshot.
    """

    rows: dict
    event_rows: dict
    times: np.ndarray
    counts: np.ndarray
    lengths: np.ndarray | None = None

    @property
    def table(self):
        """pandas DataFrame: one row per defect and snapshot."""
        pd = require("pandas", extra="batch", purpose="Tracks.table")
        return pd.DataFrame(self.rows)

    @property
    def events(self):
        """pandas DataFrame of the events (creation, annihilation, collapse, ...)."""
        pd = require("pandas", extra="batch", purpose="Tracks.events")
        return pd.DataFrame(self.event_rows)

    @property
    def n_trajectories(self) -> int:
        return int(np.unique(self.rows["trajectory"]).size) if len(self.rows["t"]) else 0

    def trajectory(self, k: int) -> dict:
        """The rows of trajectory ``k``, in time order."""
        sel = self.rows["trajectory"] == k
        return {name: v[sel] for name, v in self.rows.items()}

    def paths(self, until: float, jump: float) -> list[tuple[int, np.ndarray]]:
        """(trajectory, positions (m, 2 or 3)) of every trajectory up to time ``until``,
        split where a step is longer than ``jump`` along an axis (a periodic wrap); pieces
        of fewer than two points are left out."""
        cols = ["x", "y", "z"] if "z" in self.rows else ["x", "y"]
        r = self.rows
        out = []
        for tid in np.unique(r["trajectory"]):
            sel = (r["trajectory"] == tid) & (r["t"] <= until)
            p = np.column_stack([r[c][sel] for c in cols])
            if len(p) < 2:
                continue
            cut = np.flatnonzero(np.abs(np.diff(p, axis=0)).max(axis=1) > jump) + 1
            out += [(int(tid), p[i]) for i in np.split(np.arange(len(p)), cut) if i.size > 1]
        return out

    def coarsening(self, quantity: str | None = None) -> tuple[float, float]:
        """(exponent, prefactor) of the fit ``N = A t^-exponent`` of the defect count
        (2-D) or the total line length (3-D, ``quantity="length"``, the default there)
        over the snapshots with t > 0 and N > 0 (least squares in log-log). Dates are
        read as seconds since the first snapshot, durations as seconds."""
        y = self.counts.astype(float)
        if quantity == "length" or (quantity is None and self.lengths is not None):
            y = np.asarray(self.lengths, float)
        t = elapsed(self.times)
        ok = (t > 0) & (y > 0)
        if ok.sum() < 2:
            return float("nan"), float("nan")
        slope, icpt = np.polyfit(np.log(t[ok]), np.log(y[ok]), 1)
        return float(-slope), float(np.exp(icpt))

    def plot(self, ax: Any = None):
        """Count (or total length) against t on log axes, with the fitted power law."""
        plt = require("matplotlib.pyplot", extra="viz", purpose="Tracks.plot")
        if ax is None:
            _, ax = plt.subplots(figsize=(4.5, 3.5))
        three_d = self.lengths is not None
        y = self.lengths if three_d else self.counts
        x = elapsed(self.times)
        ax.loglog(x, y, "o", label="lines: total length" if three_d else "defects")
        nu, A = self.coarsening()
        if np.isfinite(nu):
            t = x[x > 0]
            ax.loglog(t, A * t**-nu, "-", label=f"fit: t^-{nu:.2f}")
        kind = np.asarray(self.times).dtype.kind
        ax.set_xlabel({"M": "seconds since the first snapshot", "m": "t (s)"}.get(kind, "t"))
        ax.set_ylabel("total line length" if three_d else "number of defects")
        ax.legend()
        return ax

    def __repr__(self) -> str:
        ev = self.event_rows["event"]
        kinds = {k: int(np.sum(ev == k)) for k in np.unique(ev)} if len(ev) else {}
        what = ", ".join(f"{v} {k}" for k, v in kinds.items()) or "no events"
        return (
            f"Tracks({self.n_trajectories} trajectories over {len(self.times)} snapshots; {what})"
        )


def _delta(a: np.ndarray, b: np.ndarray, period: np.ndarray) -> np.ndarray:
    """Pairwise displacements b - a (minimum image where period > 0)."""
    d = b[None, :, :] - a[:, None, :]
    per = np.where(period > 0, period, 1.0)
    return d - np.where(period > 0, period, 0.0) * np.round(d / per)


def link(
    positions: list[np.ndarray],
    labels: list[np.ndarray],
    max_distance: float,
    period: np.ndarray,
) -> list[np.ndarray]:
    """Trajectory ids of every defect of every snapshot (a defect of snapshot k + 1
    continues the matched one of snapshot k, or starts a new id)."""
    from scipy.optimize import linear_sum_assignment

    ids: list[np.ndarray] = []
    nxt = 0
    for k, (p, lab) in enumerate(zip(positions, labels)):
        cur = np.full(len(p), -1)
        if k > 0 and len(p) and len(positions[k - 1]):
            q, ql = positions[k - 1], labels[k - 1]
            dist = np.linalg.norm(_delta(q, p, period), axis=2)
            cost = np.where((ql[:, None] == lab[None, :]) & (dist <= max_distance), dist, 1e12)
            r, c = linear_sum_assignment(cost)
            good = cost[r, c] < 1e12
            cur[c[good]] = ids[k - 1][r[good]]
        new = cur < 0
        cur[new] = nxt + np.arange(int(new.sum()))
        nxt += int(new.sum())
        ids.append(cur)
    return ids


def track_points(defects: list, times, max_distance: float, period: np.ndarray) -> Tracks:
    """Trajectories and events of 2-D point defects (one Defects per snapshot)."""
    pos = [np.asarray(d.positions, float).reshape(-1, 2) for d in defects]
    ch = [np.round(2 * np.asarray(d.charges, float)).astype(int) for d in defects]
    ids = link(pos, ch, max_distance, period[:2])
    t = time_array(times)
    rows = {
        "trajectory": np.concatenate(ids) if ids else np.zeros(0, int),
        "t": np.concatenate([np.full(len(p), t[k]) for k, p in enumerate(pos)]),
        "x": np.concatenate([p[:, 0] for p in pos]),
        "y": np.concatenate([p[:, 1] for p in pos]),
        "charge": np.concatenate([c / 2.0 for c in ch]),
    }
    ev: dict[str, list] = {"t": [], "event": [], "x": [], "y": [], "trajectories": []}
    for k in range(1, len(pos)):
        gone = [i for i in range(len(ids[k - 1])) if ids[k - 1][i] not in set(ids[k])]
        born = [i for i in range(len(ids[k])) if ids[k][i] not in set(ids[k - 1])]
        _pair_events(ev, t[k], pos[k - 1], ch[k - 1], ids[k - 1], gone, max_distance, period,
                     "annihilation", "disappearance")  # fmt: skip
        _pair_events(ev, t[k], pos[k], ch[k], ids[k], born, max_distance, period,
                     "creation", "appearance")  # fmt: skip
    events = {
        "t": np.asarray(ev["t"], t.dtype),
        "event": np.asarray(ev["event"], dtype="<U13"),
        "x": np.asarray(ev["x"], float),
        "y": np.asarray(ev["y"], float),
        "trajectories": np.asarray(ev["trajectories"], dtype=object),
    }
    return Tracks(rows, events, t, np.array([len(p) for p in pos]))


def _pair_events(ev, t, p, ch, ids, which, max_distance, period, paired, single) -> None:
    """Pair opposite charges among ``which`` (greedy by distance) into ``paired`` events;
    the rest become ``single`` events."""
    left = list(which)
    while left:
        i = left.pop(0)
        best, bd = None, 2.0 * max_distance
        for j in left:
            if ch[j] == -ch[i]:
                d = float(np.linalg.norm(_delta(p[i : i + 1], p[j : j + 1], period[:2])[0, 0]))
                if d < bd:
                    best, bd = j, d
        if best is None:
            ev["t"].append(t)
            ev["event"].append(single)
            ev["x"].append(p[i, 0])
            ev["y"].append(p[i, 1])
            ev["trajectories"].append(str(ids[i]))
            continue
        left.remove(best)
        mid = p[i] + 0.5 * _delta(p[i : i + 1], p[best : best + 1], period[:2])[0, 0]
        ev["t"].append(t)
        ev["event"].append(paired)
        ev["x"].append(mid[0])
        ev["y"].append(mid[1])
        ev["trajectories"].append(f"{ids[i]},{ids[best]}")


def _centroids(lines) -> np.ndarray:
    """Centroid of every line (its points are unwrapped), folded into a periodic box."""
    c = np.array([lines.line(k).mean(axis=0) for k in range(len(lines))]).reshape(-1, 3)
    per = lines.period
    if np.any(per > 0) and len(c):
        c = np.where(per > 0, lines.origin + np.mod(c - lines.origin, np.where(per > 0, per, 1)), c)
    return c


def track_lines(lines_list: list, times, max_distance: float, period: np.ndarray) -> Tracks:
    """Trajectories and events of 3-D disclination lines (by centroid, same kind)."""
    kinds = ("loop", "spanning", "open")
    cen = [_centroids(L) for L in lines_list]
    lab = [np.array([kinds.index(str(k)) for k in L.kind], int) for L in lines_list]
    ids = link(cen, lab, max_distance, period)
    t = time_array(times)
    lengths = [L.lengths for L in lines_list]
    rows = {
        "trajectory": np.concatenate(ids) if ids else np.zeros(0, int),
        "t": np.concatenate([np.full(len(c), t[k]) for k, c in enumerate(cen)]),
        "x": np.concatenate([c[:, 0] for c in cen]),
        "y": np.concatenate([c[:, 1] for c in cen]),
        "z": np.concatenate([c[:, 2] for c in cen]),
        "kind": np.concatenate([np.asarray(L.kind, "<U8") for L in lines_list]),
        "length": np.concatenate(lengths),
        "beta": np.concatenate([L.mean_beta for L in lines_list]),
    }
    ev: dict[str, list] = {"t": [], "event": [], "x": [], "y": [], "z": [], "trajectories": []}

    def add(tk, name, c, tid):
        ev["t"].append(tk)
        ev["event"].append(name)
        ev["x"].append(c[0])
        ev["y"].append(c[1])
        ev["z"].append(c[2])
        ev["trajectories"].append(str(tid))

    for k in range(1, len(cen)):
        now = {int(i): j for j, i in enumerate(ids[k])}
        for j, i in enumerate(ids[k - 1]):
            if int(i) not in now:
                name = "collapse" if lab[k - 1][j] == 0 else "disappearance"
                add(t[k], name, cen[k - 1][j], i)
            elif lab[k - 1][j] == 0 and lengths[k][now[int(i)]] < 0.9 * lengths[k - 1][j]:
                add(t[k], "shrinkage", cen[k][now[int(i)]], i)
        before = {int(i) for i in ids[k - 1]}
        for j, i in enumerate(ids[k]):
            if int(i) not in before:
                add(t[k], "creation", cen[k][j], i)
    events = {
        "t": np.asarray(ev["t"], t.dtype),
        "event": np.asarray(ev["event"], dtype="<U13"),
        "x": np.asarray(ev["x"], float),
        "y": np.asarray(ev["y"], float),
        "z": np.asarray(ev["z"], float),
        "trajectories": np.asarray(ev["trajectories"], dtype=object),
    }
    counts = np.array([len(c) for c in cen])
    total = np.array([float(np.sum(v)) for v in lengths])
    return Tracks(rows, events, t, counts, total)


def track_defects(found: list, ctx: Any, max_distance: float | None = None) -> Tracks:
    """Tracks of the defects of every snapshot of a field (``found``: one Defects or
    DisclinationLines per snapshot; ``ctx``: the field's context)."""
    three_d = isinstance(found[0], DisclinationLines)
    if ctx.periodic:
        period = np.array([ctx.nx * ctx.dx, ctx.ny * ctx.dy, ctx.nz * ctx.dz if three_d else 0.0])
    else:
        period = np.zeros(3)
    if max_distance is None:
        pos = [_centroids(f) if three_d else np.asarray(f.positions) for f in found]
        nn = []
        for p in pos:
            if len(p) > 1:
                d = np.linalg.norm(p[:, None] - p[None], axis=-1)
                np.fill_diagonal(d, np.inf)
                nn.append(d.min(axis=1))
        typical = 0.5 * float(np.median(np.concatenate(nn))) if nn else 0.0
        max_distance = max(5.0 * ctx.l_n, typical)
    max_distance = check_positive(max_distance, name="max_distance")
    fn = track_lines if three_d else track_points
    return fn(found, ctx.times, max_distance, period)
