"""The typed device arrays of a batch that the model does not hold: the schedule, the state and
the records (the model's are in :mod:`warpcat.model.arrays`).

Shapes lead with the variants V; n nodes, P pantographs, W contact wires, S stages, N supports
(of all wires), D droppers, m samples. Scalars are in the batch's precision.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any


@dataclass
class Schedule:
    """Which line each variant reads and where it ends."""

    line_of: Any     #: the row of each variant's line in the batch's LineArrays, (V,) int
    end_step: Any    #: each variant's own last step + 1 (its run alone), (V,) int


@dataclass
class State:
    """What a step reads and writes (in/out of every launch)."""

    u: Any           #: displacement of every node from the static configuration [m], (V, n) vec3
    vel: Any         #: velocity of every node (half-step, leapfrog) [m/s], (V, n) vec3
    force: Any       #: scratch of the variant loop: the force on every node this step [N], (V, n) vec3
    py: Any          #: stage displacements from the static state [m], (V, P, S)
    pv: Any          #: stage velocities [m/s], (V, P, S)
    p_elem: Any      #: the element each head's next walk on each contact wire starts from, (V, P W) int (p W + w)
    acc_f: Any       #: sum of the contact force over the current sample's steps [N], (V, P)
    acc_loss: Any    #: steps without contact in the current sample, (V, P)
    acc_fw: Any      #: sum of each contact wire's force over the current sample's steps [N], (V, P W) (W > 1)
    slack_prev: Any  #: 1 where a dropper was slack in the last step, (V, D) int
    status: Any      #: 0 running or done, 1 stopped (runaway or non-finite), (V,) int
    fail_step: Any   #: the step a variant stopped at, (V,) int
    fail_node: Any   #: the first runaway node, -1 - p for pantograph p, 2**31 - 1 if none, (V,) int


@dataclass
class Records:
    """The recorded channels, one sample every ``steps_per_sample`` steps."""

    rec_force: Any     #: mean contact force over each sample interval [N], (V, P, m)
    rec_loss: Any      #: share of the sample's steps without contact [-], (V, P, m)
    rec_head_z: Any    #: head height at the sample's end [m], (V, P, m)
    rec_stage: Any     #: stage displacements at the sample's end [m], (V, P, S, m)
    rec_uplift: Any    #: contact-wire displacement at every support [m], (V, N, m)
    rec_slack: Any     #: number of slack droppers in the sample's last step, (V, m) int
    rec_force_wire: Any  #: mean contact force of each contact wire [N], (V, P W, m) (p W + w; (V, 0, m) for W = 1:
    #: the one wire's force is rec_force)
    slack_time: Any    #: time each dropper spent slack [s], (V, D)
    slack_events: Any  #: times each dropper went slack, (V, D) int
