"""Recorded channels of a simulated batch, as arrays and as pandas DataFrames.

Shapes lead with the variant axis V; P pantographs (0 = front), S stages (0 = head), W contact wires
(from 0: section after section, each section's in the case's order), N supports of the line, U uplift
points (every support of every contact wire), D droppers, n samples at ``sample_rate_hz``. Numbering
(docs/engine.md, "Numbering"): variants, pantographs, stages, contact wires and supports from 0; spans
and the droppers within a span from 1. Samples after
a variant's run ended (variants of a batch with different speeds) and samples while a pantograph is
off the line are NaN in head_x_m.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pandas as pd


NO_NODE = 2 ** 31 - 1
_KIND_NAMES = {0: "contact wire", 1: "messenger wire", 2: "stitch wire", 3: "steady-arm pin", 4: "yoke"}


def failure_place(mesh, node: int, time_s: float, system=None) -> str:
    """Where a variant failed, in words: a catenary node with its wire and position, or a pantograph."""
    if node < 0:
        p = -1 - node
        text = f"pantograph {p} (non-finite head state)"
        if system is not None and np.isfinite(time_s):
            a = system.variant
            text += f" at x = {a.line_x0 + a.speed * time_s - p * a.spacing:.2f} m"
        return text
    if node == NO_NODE or mesh is None or node >= len(mesh.node_x_m):
        return "unknown place"
    kind = _KIND_NAMES.get(int(mesh.node_kind[node]), "node")
    return f"{kind} node {node} at x = {mesh.node_x_m[node]:.2f} m"


@dataclass
class Result:
    """Recorded channels of V variants.

    time_s: sample times [s], shape (n,) (end of each sample interval); n is the batch's longest
        run: a variant that ends earlier (a faster one) has NaN in its channels after its own end
        (0 in slack_droppers), and its slack totals cover its own run only
    sample_rate_hz: recording rate [Hz]
    head_x_m: head position along the line [m], (V, P, n), NaN when off the line
    contact_force_N: contact force on each head (the sum over the contact wires), mean over each sample
        interval [N], (V, P, n)
    contact_force_wire_N: the part of it from each contact wire [N], (V, P, W, n); with one contact
        wire, contact_force_N itself
    contact_loss_fraction: share of steps of each sample interval without contact [-], (V, P, n)
    head_z_m: head height [m], (V, P, n)
    stage_z_m: stage displacements from the static position [m], (V, P, S, n)
    uplift_m: contact-wire vertical displacement at each support of each contact wire from its static
        position [m], (V, U, n), wire after wire
    support_x_m: support positions of the line [m], (N,)
    uplift_x_m, uplift_wire: position [m] and contact wire of each uplift point, (U,); with one contact
        wire uplift_x_m is support_x_m
    slack_droppers: number of slack droppers at each sample [-], (V, n)
    dropper_slack_time_s: time each dropper spent slack [s], (V, D)
    dropper_slack_events: number of times each dropper went slack [-], (V, D)
    speed_kmh: speed of each variant [km/h], (V,)
    status: 0 = ok, 1 = non-finite or runaway state (see failure_time_s), (V,)
    failure_time_s: time of the failure [s], NaN when ok, (V,)
    failure_node: the first node whose displacement exceeded 10 m or became non-finite; -1 - p for
        pantograph p (non-finite head); NO_NODE when ok, (V,)
    failure_where: the place in words ("contact wire node 812 at x = 203.00 m"), "" when ok
    dt_s: time step [s]; timings: wall times of the phases [s]
    layout: the kernel layout that ran (warpcat.engine.layouts); layout_note: why it is not the device's
        usual one, "" if it is (or was asked for)
    """

    time_s: np.ndarray
    sample_rate_hz: float
    head_x_m: np.ndarray
    contact_force_N: np.ndarray
    contact_loss_fraction: np.ndarray
    head_z_m: np.ndarray
    stage_z_m: np.ndarray
    uplift_m: np.ndarray
    support_x_m: np.ndarray
    slack_droppers: np.ndarray
    dropper_slack_time_s: np.ndarray
    dropper_slack_events: np.ndarray
    speed_kmh: np.ndarray
    status: np.ndarray
    failure_time_s: np.ndarray
    dt_s: float
    cases: list
    statics: list
    variant_ids: np.ndarray
    timings: dict = field(default_factory=dict)
    device: str = "cpu"
    failure_node: np.ndarray = None
    failure_where: list = field(default_factory=list)
    contact_force_wire_N: np.ndarray = None
    uplift_x_m: np.ndarray = None
    uplift_wire: np.ndarray = None
    layout: str = ""
    layout_note: str = ""

    def __post_init__(self):
        # a result of one contact wire (every reference solver's): the wire's force is the total
        if self.contact_force_wire_N is None:
            self.contact_force_wire_N = np.asarray(self.contact_force_N)[:, :, None, :]
        if self.uplift_x_m is None:
            self.uplift_x_m = np.asarray(self.support_x_m)
            self.uplift_wire = np.zeros(len(self.uplift_x_m), int)

    @property
    def n_contact_wires(self) -> int:
        return self.contact_force_wire_N.shape[2]

    @classmethod
    def from_batch(cls, batch, timings: dict) -> "Result":
        rec = {k: v.numpy().astype(np.float64) for k, v in vars(batch.records).items()}
        st = {k: v.numpy() for k, v in vars(batch.state).items() if k in ("status", "fail_step", "fail_node")}
        V, P = len(batch.systems), batch.n_panto
        n = batch.n_samples
        # a batch runs as long as its slowest variant; the others stop at their own end, and
        # their samples after it hold no data: NaN (the slack count: 0; the head position too, as
        # in the variant's run alone, which has no such samples)
        own = batch.own_samples
        for v in np.nonzero(own < n)[0]:
            for k in ("rec_force", "rec_loss", "rec_head_z", "rec_stage", "rec_uplift", "rec_force_wire"):
                rec[k][v, ..., own[v]:] = np.nan
        t = (np.arange(n) + 1) * batch.sample_dt
        # head position at the middle of each sample interval (the force is its interval mean)
        tm = t - batch.sample_dt / 2
        head_x = np.full((V, P, n), np.nan)
        for v, s in enumerate(batch.systems):
            a = s.variant
            for p in range(P):
                x = a.line_x0 + a.speed * tm - p * a.spacing
                on = (x >= a.line_x0) & (x <= a.line_x1) & (np.arange(n) < own[v])
                head_x[v, p, on] = x[on]
        status = st["status"].copy()
        fail = np.where(status != 0, (st["fail_step"] + 1) * batch.dt, np.nan)
        fail_node = np.where(status != 0, st["fail_node"], NO_NODE)
        where = [failure_place(s.statics.mesh, int(k), float(tf), s) if st_ != 0 else ""
                 for s, k, tf, st_ in zip(batch.systems, fail_node, fail, status)]
        W = batch.n_wire
        force_wire = rec["rec_force_wire"].reshape(V, P, W, n) if W > 1 else None
        s0 = batch.systems[0]
        sup = np.asarray(s0.topology.support_node)
        return cls(
            time_s=t, sample_rate_hz=1.0 / batch.sample_dt, head_x_m=head_x, contact_force_wire_N=force_wire,
            uplift_x_m=np.asarray(s0.statics.mesh.node_x_m[sup]) if W > 1 else None,
            uplift_wire=np.asarray(s0.topology.support_wire) if W > 1 else None,
            contact_force_N=rec["rec_force"], contact_loss_fraction=rec["rec_loss"],
            head_z_m=rec["rec_head_z"], stage_z_m=rec["rec_stage"], uplift_m=rec["rec_uplift"],
            support_x_m=np.asarray(batch.systems[0].statics.mesh.support_x_m),
            slack_droppers=rec["rec_slack"].astype(int), dropper_slack_time_s=rec["slack_time"],
            dropper_slack_events=rec["slack_events"].astype(int),
            speed_kmh=np.array([s.case.scenario.speed_kmh for s in batch.systems]),
            status=status, failure_time_s=fail, failure_node=fail_node, failure_where=where, dt_s=batch.dt,
            cases=[s.case for s in batch.systems], statics=[s.statics for s in batch.systems],
            variant_ids=np.arange(V), timings=timings, device=batch.device,
        )

    @property
    def n_variants(self) -> int:
        return len(self.cases)

    def contact(self, filtered: bool = False) -> pd.DataFrame:
        """Long table per variant (from 0), pantograph (from 0, the front one) and sample: time_s, x_m,
        contact_force_N (the total on the head), contact_force_wire_<k>_N (the part of contact wire k, from
        0, section after section; with one wire, the total), contact_loss_fraction, head_z_m and
        stage_<s>_z_m (only samples on the line).

        filtered: also ``contact_force_filtered_N``, beside the raw force, low-pass filtered with the
        case's ``evaluation.lowpass_hz`` and ``filter_order`` as the statistics are
        (:func:`warpcat.analysis.filtered.filtered_contact_force`; NaN on a stretch too short to filter).
        """
        V, P, n = self.contact_force_N.shape
        if filtered:
            from warpcat.analysis.filtered import filtered_contact_force

            force_filtered = filtered_contact_force(self)
        frames = []
        for v in range(V):
            for p in range(P):
                on = np.isfinite(self.head_x_m[v, p])
                d = {"variant": self.variant_ids[v], "pantograph": p, "time_s": self.time_s[on],
                     "x_m": self.head_x_m[v, p, on], "contact_force_N": self.contact_force_N[v, p, on],
                     **({"contact_force_filtered_N": force_filtered[v, p, on]} if filtered else {}),
                     **{f"contact_force_wire_{k}_N": self.contact_force_wire_N[v, p, k, on]
                        for k in range(self.n_contact_wires)},
                     "contact_loss_fraction": self.contact_loss_fraction[v, p, on],
                     "head_z_m": self.head_z_m[v, p, on]}
                for s in range(self.stage_z_m.shape[2]):
                    d[f"stage_{s}_z_m"] = self.stage_z_m[v, p, s, on]
                frames.append(pd.DataFrame(d))
        return pd.concat(frames, ignore_index=True)

    def uplift(self) -> pd.DataFrame:
        """Long table per variant, contact wire, support and sample: ``variant`` (from 0), ``wire`` (the
        contact wire, from 0), ``support`` (from 0: the wire's supports along the line), support_x_m,
        time_s, uplift_m."""
        V, N, n = self.uplift_m.shape
        wire = np.asarray(self.uplift_wire)
        support = np.concatenate([np.arange(np.sum(wire == w)) for w in np.unique(wire)])
        return pd.DataFrame({
            "variant": np.repeat(self.variant_ids, N * n),
            "wire": np.tile(np.repeat(wire, n), V),
            "support": np.tile(np.repeat(support, n), V),
            "support_x_m": np.tile(np.repeat(self.uplift_x_m, n), V),
            "time_s": np.tile(self.time_s, V * N),
            "uplift_m": self.uplift_m.reshape(-1),
        })

    def droppers(self) -> pd.DataFrame:
        """Per variant and dropper: ``variant`` (from 0), ``wire`` (the contact wire it holds, from 0; -1 for
        a yoke's dropper, which holds both wires of a twin contact wire),
        ``span`` (from 1), ``dropper`` (its number within the span, from 1), x_m, static length and force,
        slack time and events."""
        rows = []
        for v, st in enumerate(self.statics):
            m = st.mesh
            rows.append(pd.DataFrame({
                "variant": self.variant_ids[v], "wire": m.dropper_wire, "span": m.dropper_span + 1,
                "dropper": m.dropper_index + 1,
                "x_m": m.node_x_m[m.dropper_lower],
                "static_length_m": st.dropper_lengths_m,
                "static_force_N": st.dropper_forces_N,
                "slack_time_s": self.dropper_slack_time_s[v], "slack_events": self.dropper_slack_events[v],
            }))
        return pd.concat(rows, ignore_index=True)
