"""Robot models for the physics benchmark (`make bench-physics`): robot v2 (envs/robot.py, body-level
drive) and robot v1 (wheel friction, physics_legacy.py), measured side by side.

A candidate is a named set of model settings: overrides of `envs.robot`'s module constants,
literal edits of the MJCF that `envs.robot.robot_xml` writes, or a replacement MJCF and drive
set-point function. `applied(candidate)` installs them for the duration of a `with` block, so
the benchmark measures a candidate through the public env API (`envs.make`, `reset`, `step`)
without editing envs/. Both backends read the constants while tracing and stepping (the C
backend reads `robot.SUBSTEPS` at each call), so build, compile and run an env inside the block.
"""

from __future__ import annotations

import contextlib
import dataclasses

from envs import drive, robot
from experiments.bench import physics_legacy


@dataclasses.dataclass(frozen=True)
class Candidate:
    name: str
    constants: dict = dataclasses.field(default_factory=dict)  # envs.robot NAME -> value
    xml_edits: tuple = ()  # (old, new): each `old` must occur in robot_xml's output
    note: str = ""
    xml_fn: object = None  # HfieldSpec -> MJCF, replacing envs.robot.robot_xml
    setpoints_fn: object = None  # replacing envs.drive.setpoints (same signature)

    def describe(self) -> dict:
        return {"name": self.name, "constants": dict(self.constants),
                "xml_edits": [list(e) for e in self.xml_edits], "note": self.note,
                "xml_fn": getattr(self.xml_fn, "__qualname__", None),
                "setpoints_fn": getattr(self.setpoints_fn, "__qualname__", None)}


def _check(candidate: Candidate):
    unknown = sorted(k for k in candidate.constants if not (k.isupper() and hasattr(robot, k)))
    if unknown:
        raise ValueError(f"candidate {candidate.name!r}: unknown envs.robot constant(s) {unknown}")
    period = candidate.constants.get("TIMESTEP", robot.TIMESTEP) * candidate.constants.get("SUBSTEPS", robot.SUBSTEPS)
    if abs(period - robot.TIMESTEP * robot.SUBSTEPS) > 1e-9:
        raise ValueError(f"candidate {candidate.name!r}: TIMESTEP x SUBSTEPS = {period} s, the control "
                         f"period must stay {robot.TIMESTEP * robot.SUBSTEPS} s")


@contextlib.contextmanager
def applied(candidate: Candidate):
    """Install `candidate` into `envs.robot` inside the block; restore everything after."""
    _check(candidate)
    saved = {k: getattr(robot, k) for k in candidate.constants}
    base_xml, base_setpoints = robot.robot_xml, drive.setpoints
    source = candidate.xml_fn or base_xml

    def edited_xml(hfield):
        xml = source(hfield)
        for old, new in candidate.xml_edits:
            if old not in xml:
                raise ValueError(f"candidate {candidate.name!r}: MJCF edit target {old!r} not found")
            xml = xml.replace(old, new)
        return xml

    try:
        for k, v in candidate.constants.items():
            setattr(robot, k, v)
        robot.robot_xml = edited_xml
        drive.setpoints = candidate.setpoints_fn or base_setpoints
        yield candidate
    finally:
        robot.robot_xml, drive.setpoints = base_xml, base_setpoints
        for k, v in saved.items():
            setattr(robot, k, v)


CURRENT = Candidate("current", note="robot v2: body-level drive (envs/robot.py): drive servos, frictionless wheels")


def contact_edit(solref: str | None = None, solimp: str | None = None) -> tuple:
    """Wheel-ground contact softness (tyre compliance), on the wheels and the terrain: MuJoCo
    mixes the two geoms' solref/solimp, so setting only one side gets half the change."""
    attrs = (f' solref="{solref}"' if solref else "") + (f' solimp="{solimp}"' if solimp else "")
    wheels = tuple((f'<geom name="{n}" type="capsule"', f'<geom name="{n}"{attrs} type="capsule"')
                   for n in robot.WHEEL_NAMES)
    return wheels + (('<geom name="terrain" type="hfield"', f'<geom name="terrain"{attrs} type="hfield"'),)


# Reference for convergence: the C engine at a 10x smaller timestep, iterations to converge.
REFERENCE = dict(TIMESTEP=0.002, SUBSTEPS=50, SOLVER_ITERATIONS=50, LS_ITERATIONS=50)
DEFAULT_TIMECONST = 0.02  # MuJoCo's default contact solref[0]


def reference_of(candidate: Candidate) -> Candidate:
    """The same model at the reference timestep and iterations. MuJoCo raises a contact's
    time constant to 2 x timestep (its `refsafe` flag), so at dt 0.02 the default solref 0.02
    acts as 0.04; a candidate without its own solref gets that effective value written out,
    so that the reference changes the timestep only, not the contact stiffness."""
    edits = candidate.xml_edits
    if not any("solref" in new for _, new in edits):
        dt = candidate.constants.get("TIMESTEP", robot.TIMESTEP)
        edits = edits + contact_edit(solref=f"{max(DEFAULT_TIMECONST, 2 * dt):g} 1")
    return Candidate(f"{candidate.name}@reference", {**candidate.constants, **REFERENCE}, edits,
                     "dt 0.002 x 50, Newton 50/50 iterations (C engine), same effective contact solref",
                     xml_fn=candidate.xml_fn, setpoints_fn=candidate.setpoints_fn)


LEGACY = Candidate("legacy_wheels", {"CHASSIS_COM_Z": 0.0},
                   note="robot v1: wheel friction (skid-steer through wheel friction), with robot v2's reset",
                   xml_fn=physics_legacy.wheel_xml, setpoints_fn=physics_legacy.wheel_setpoints)
CANDIDATES = {c.name: c for c in (CURRENT, LEGACY)}
DEFAULT_CANDIDATES = ("current", "legacy_wheels")  # robot v2's cost and robot v1's disagreement, side by side
