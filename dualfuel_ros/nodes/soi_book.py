"""Which SOI command each cylinder's injection uses: the plant's per-firing bookkeeping (no ROS).

Every cylinder's ``engine/soi_cmd`` carries one command per engine cycle (docs/topics.md), so the
k-th command a cylinder receives is the one for its k-th injection, whenever it arrives. Against
the cylinder's injections closed so far a command is

- on time: for the coming injection, after the cylinder's IVC data of that cycle are out;
- early: for the coming injection, before its IVC data (the adaptive law needs only the
  engine-wide inputs and the cylinder's previous CA50); kept for the injection;
- late: for an injection already closed (that injection used the held SOI); it becomes the held
  SOI of the cylinder, the latest command the injector has;
- a duplicate: more commands than cycles (a second publisher, a repeated message): it replaces
  the command of the coming injection, and the count is resynchronised to it;
- rejected: not finite; it counts as its cycle's command and the held SOI is used instead
  (:class:`~dualfuel_ros.engine.commands.PlantCommands`, which also keeps the held SOIs).

An injection closed without its command is late: it takes the cylinder's held SOI.

Commands are matched to injections by count, so a command lost on the way (the topic is
reliable) or a controller that skips a cycle would leave every later command of that cylinder
one injection late; the per-cylinder late count on /diagnostics then grows every cycle.

>>> book = SoiBook([1, 2], PlantCommands({1: -5.0, 2: -5.0}))
>>> book.ivc_published(1, now=0.0)
>>> book.command(1, -6.0, now=0.002)[0], book.command(2, -7.0, now=0.003)[0]
('on_time', 'early')
>>> book.close(1), book.close(2), book.counts()
((-6.0, False), (-7.0, False), {'late_soi': 0, 'early_soi': 1, 'duplicate_soi': 0, 'bad_soi': 0})
"""

from __future__ import annotations

from dualfuel_ros.engine.commands import PlantCommands

ON_TIME, EARLY, LATE, DUPLICATE, REJECTED = "on_time", "early", "late", "duplicate", "rejected"


class SoiBook:
    """The SOI commands of each cylinder's injections (see the module docstring).

    Parameters
    ----------
    cylinders : iterable of int
        Cylinder numbers.
    commands : PlantCommands
        The plant's command checks and held SOIs (each cylinder's SOI before its first
        command, CAD aTDC).
    """

    def __init__(self, cylinders, commands: PlantCommands):
        self.cylinders = tuple(cylinders)
        self.commands = commands
        self.closed = {c: 0 for c in self.cylinders}     # injections closed so far
        self.received = {c: 0 for c in self.cylinders}   # commands received so far
        self.pending: dict[int, float] = {}              # command for the coming injection
        self.open: dict[int, float] = {}                 # IVC data out: the time they went out
        self.late = {c: 0 for c in self.cylinders}
        self.early = 0
        self.duplicate = 0
        self.delays: list[float] = []                    # IVC data to on-time command, s

    def ivc_published(self, c: int, now: float) -> None:
        """Cylinder ``c``'s IVC data of its coming injection went out at ``now`` (s)."""
        self.open[c] = now

    @property
    def held(self) -> dict[int, float]:
        """Each cylinder's held SOI, CAD aTDC."""
        return self.commands.held_soi

    @property
    def bad(self) -> int:
        """Commands rejected as not finite."""
        return self.commands.bad_soi

    def command(self, c: int, value: float, now: float) -> tuple[str, str]:
        """Book a SOI command of cylinder ``c`` received at ``now`` (s).

        Returns its kind (``on_time``, ``early``, ``late``, ``duplicate``, ``rejected``) and,
        when rejected, the problem in words.
        """
        k, coming = self.received[c], self.closed[c]
        self.received[c] += 1
        soi, problem = self.commands.soi(c, value)
        if k < coming:
            if not problem:
                self.commands.applied(c, soi)
            return (REJECTED, problem) if problem else (LATE, "")
        if k > coming:
            self.duplicate += 1
            self.received[c] = coming + 1
        elif c in self.open:
            self.delays.append(now - self.open[c])
        else:
            self.early += 1
        self.pending[c] = float(soi)
        if problem:
            return REJECTED, problem
        return (DUPLICATE if k > coming else ON_TIME if c in self.open else EARLY), ""

    def has_command(self, c: int) -> bool:
        """Whether cylinder ``c``'s coming injection has its command."""
        return c in self.pending

    def close(self, c: int) -> tuple[float, bool]:
        """Close cylinder ``c``'s coming injection: return (its SOI, whether it was late)."""
        self.closed[c] += 1
        self.open.pop(c, None)
        if c in self.pending:
            return self.pending.pop(c), False
        self.late[c] += 1
        return self.held[c], True

    def applied(self, c: int, soi: float) -> None:
        """Record that cylinder ``c``'s injector applied ``soi``: held until a new command."""
        self.commands.applied(c, float(soi))

    @property
    def late_soi(self) -> int:
        """Injections of every cylinder closed without their command."""
        return sum(self.late.values())

    def counts(self) -> dict[str, int]:
        """Return the engine-wide counts, as the plant reports them on /diagnostics."""
        return {"late_soi": self.late_soi, "early_soi": self.early,
                "duplicate_soi": self.duplicate, "bad_soi": self.bad}
