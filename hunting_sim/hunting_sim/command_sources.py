"""Which publisher of ``actuator_command`` the simulator obeys (docs/reliability.md, fault 1).

No ROS import. The simulator node hands every received command's publisher GID (from the
message info) to ``CommandSources.admit`` before the command reaches the fail-safe; only the
admitted publisher's commands are ever offered to ``CommandGuard``. Rules:

* **The controller is one node.** With ``controller_node_name`` set, that node (its name, or
  ``/namespace/name``); otherwise the first matched publisher: the only one matched before
  step 0 (``preset``), or, when several were, the node of the first whose command arrives.
* Its current writer (one GID) is obeyed. A second writer of the same node name takes over only
  when the obeyed writer has been silent for longer than ``takeover_s`` (the watchdog: the
  plant is in fallback by then anyway), or, without a clock, has left the graph: a controller
  killed and restarted. DDS keeps a killed participant in the graph until its lease expires
  (20 s by default in Fast DDS), so silence, not the graph, is the test. While the obeyed
  writer talks, a newcomer of the same name is a stranger (two nodes claiming one name). A
  writer is known by its name once the graph names its node (rmw_fastrtps reports a
  placeholder until the participant's node list arrives: usually milliseconds, 1.3 s and more
  than 4.4 s on a loaded machine). Until then the command's own ``sender`` field, the node
  that says it computed the command, stands in: the restarted controller is obeyed from its
  first command. When the graph names the writer, the graph's name counts; a writer whose
  claim the graph contradicts is a stranger from then on (``false_claims``), and a takeover it
  won on the false claim is undone. A writer with neither a name nor a claim is not obeyed
  until the graph names it; ``last_takeover_wait_s`` reports how long a takeover waited.
* Every other writer is a **stranger**: its commands are dropped, counted per writer, and
  reported with the node name the ROS graph gives for it.

The graph is read through ``lookup(gid) -> (node_name or None, live)`` (the node implements it
with ``get_publishers_info_by_topic``), called only for writers not seen before and when a
candidate controller writer appears, never per command of a known writer. Without DDS-Security
a node name is a claim, not an identity: a stranger that starts before the controller, or one
that names itself as the controller, is obeyed (README, 'Security').
"""

from __future__ import annotations

from dataclasses import dataclass, field

__all__ = ['CommandSources', 'gid_key', 'graph_node_name', 'name_matches']

# What rmw_fastrtps names an endpoint whose participant's node list has not arrived yet (the
# writer is discovered before the node): not a name. A restarted controller's first commands
# come in that window; taken as a name, it made the restarted controller a stranger for good.
_UNKNOWN_NODE = '_NODE_NAME_UNKNOWN_'
_UNKNOWN_NAMESPACE = '_NODE_NAMESPACE_UNKNOWN_'
# An unnamed writer is looked up again on each of its first commands (the graph usually names
# it within milliseconds), then on every 8th: when the first ros_discovery_info sample is lost
# it comes with the next heartbeat, 1.4 s later in one CI-like run (one lookup is a graph-cache
# read, tens of microseconds; a writer the graph never names costs one per 8 commands).
_EAGER_LOOKUPS = 200
_LOOKUP_EVERY = 8


def graph_node_name(namespace: str, node_name: str) -> str | None:
    """'/ns/name' of a ROS graph endpoint's node; None while the graph does not know it."""
    if not node_name or node_name == _UNKNOWN_NODE or namespace == _UNKNOWN_NAMESPACE:
        return None
    return f'{namespace.rstrip("/")}/{node_name}'


def _look_again(count: int) -> bool:
    return count < _EAGER_LOOKUPS or count % _LOOKUP_EVERY == 0


def gid_key(gid) -> bytes | None:
    """A hashable key of a DDS writer GID as rclpy gives it (dict with 'data', a list of ints,
    or bytes); None when there is none. Keys are the first 16 bytes: the graph's endpoint GIDs
    and the message info's may differ in padding length."""
    if gid is None:
        return None
    if isinstance(gid, dict):
        gid = gid.get('data')
        if gid is None:
            return None
    if isinstance(gid, (bytes, bytearray)):  # what rclpy's message info gives: no copy loop
        return bytes(gid[:16])
    try:
        return bytes(bytearray(int(b) & 0xFF for b in gid))[:16]
    except (TypeError, ValueError):
        return None


def name_matches(wanted: str, node_name: str | None) -> bool:
    """``wanted`` ('controller' or '/ns/controller') names the node ``node_name``
    (fully qualified, '/ns/name' or '/name')."""
    if not node_name:
        return False
    fq = node_name if node_name.startswith('/') else '/' + node_name
    if wanted.startswith('/'):
        return fq == wanted
    return fq.rsplit('/', 1)[-1] == wanted


@dataclass
class _Writer:
    name: str | None
    commands: int = 0
    first_seen: float | None = None
    confirmed: bool = True  # False: ``name`` is the writer's own claim, the graph not asked yet
    false_claim: str = ''  # the sender name it claimed and the graph contradicted


@dataclass
class CommandSources:
    """Admission of command publishers (module docstring). ``lookup`` may be None (no graph:
    every writer is anonymous, the first one is obeyed)."""

    controller_node_name: str = ''
    lookup: object = None
    takeover_s: float = 0.01
    _last_obeyed: float | None = None
    obeyed: bytes | None = None
    controller_name: str | None = None
    switches: int = 0
    strangers: dict = field(default_factory=dict)  # gid -> _Writer
    stranger_commands: int = 0
    obeyed_commands: int = 0
    anonymous: int = 0
    # seconds from a restarted controller's first command to its takeover: the time the graph
    # took to name its node (commands of an unnamed writer are not obeyed)
    last_takeover_wait_s: float | None = None
    false_claims: int = 0  # writers whose sender claim the graph contradicted
    _now: float | None = None  # commands without a GID (an RMW that gives none): admitted
    _confirmed: bool = True  # False: the obeyed writer is known by its claim only
    # (obeyed, controller_name, _last_obeyed) before a takeover on an unconfirmed claim
    _before: tuple | None = None

    def _look(self, key: bytes) -> tuple[str | None, bool]:
        if self.lookup is None:
            return None, True
        return self.lookup(key)

    def _name(self, key: bytes, claim: str | None) -> tuple[str | None, bool, str]:
        """(name, confirmed, false claim): the graph's name of the writer, or its claim while
        the graph has none (then confirmed is False); the claim when the graph contradicts it
        ('' otherwise)."""
        name = self._look(key)[0]
        if name is None:
            return (claim or None), not claim, ''
        return name, True, ('' if not claim or self._check_claim(claim, name) else claim)

    def _check_claim(self, name: str | None, gname: str) -> bool:
        """The graph named a writer known by its claim ``name``: True when they agree."""
        if name is None or name == gname:
            return True
        self.false_claims += 1
        return False

    def preset(self, gid, name: str | None) -> bool:
        """Before step 0: the one matched writer (of the named node, when one is named) is the
        controller. True when it was taken."""
        key = gid_key(gid)
        if key is None or self.obeyed is not None:
            return False
        if self.controller_node_name and not name_matches(self.controller_node_name, name):
            return False
        self.obeyed, self.controller_name = key, name
        return True

    def admit(self, gid, now: float | None = None, claim: str | None = None) -> bool:
        """True when the command from writer ``gid``, arrived at ``now`` (any clock in
        seconds; None: no clock), claiming to come from node ``claim`` (its ``sender``; empty
        or None: no claim), is the controller's."""
        self._now = now
        key = gid_key(gid)
        if key is None:
            self.anonymous += 1
            return True
        if claim and not claim.startswith('/'):
            claim = '/' + claim  # fully qualified, as the graph names nodes
        if key == self.obeyed:
            self._last_obeyed = now
            self.obeyed_commands += 1
            if (self.controller_name is None or not self._confirmed) \
                    and _look_again(self.obeyed_commands):
                gname = self._look(key)[0]  # the graph may name it by now
                if gname is not None:
                    if not self._confirmed and not self._check_claim(self.controller_name,
                                                                     gname):
                        return self._undo_takeover(key, gname, now)
                    self.controller_name, self._confirmed = gname, True
            return True
        w = self.strangers.get(key)
        if w is not None:
            if (w.name is None or not w.confirmed) and _look_again(w.commands):
                gname = self._look(key)[0]  # the graph may name it by now
                if gname is not None:
                    if not w.confirmed and not self._check_claim(w.name, gname):
                        w.false_claim = w.name
                    w.name, w.confirmed = gname, True
            if w.name is None and claim:
                w.name, w.confirmed = claim, False
            if not self._restarted(w.name):
                w.commands += 1
                self.stranger_commands += 1
                return False
            name, confirmed, false_claim = w.name, w.confirmed, w.false_claim
        else:
            name, confirmed, false_claim = self._name(key, claim)
        if self._may_take_over(name):
            if self.obeyed is not None:
                self.switches += 1
                seen = w.first_seen if w is not None else now
                self.last_takeover_wait_s = (now - seen if now is not None and seen is not None
                                             else None)
            self._before = None if confirmed else (self.obeyed, self.controller_name,
                                                   self._last_obeyed)
            self.obeyed = key
            self._last_obeyed = now
            self._confirmed = confirmed
            if name is not None:
                self.controller_name = name
            self.strangers.pop(key, None)
            return True
        # a new writer (a known stranger that may not take over returned above)
        self.strangers[key] = _Writer(name, commands=1, first_seen=now, confirmed=confirmed,
                                      false_claim=false_claim)
        self.stranger_commands += 1
        return False

    def _undo_takeover(self, key: bytes, gname: str, now: float | None) -> bool:
        """The obeyed writer took over on a claim the graph now contradicts: it becomes a
        stranger and the controller before it is the one obeyed again."""
        claimed = self.controller_name or ''
        if self._before is not None:
            self.obeyed, self.controller_name, self._last_obeyed = self._before
            if self.obeyed is not None:
                self.switches -= 1
        else:
            self.obeyed, self.controller_name = None, None
        self._before, self._confirmed = None, True
        self.obeyed_commands -= 1
        self.strangers[key] = _Writer(gname, commands=1, first_seen=now,
                                      false_claim=claimed)
        self.stranger_commands += 1
        return False

    def _same_node(self, name: str | None) -> bool:
        if self.controller_node_name:
            return name_matches(self.controller_node_name, name)
        return name is not None and name == self.controller_name

    def _restarted(self, name: str | None) -> bool:
        """A writer of the controller's node while the obeyed writer is silent (or, without
        a clock, has left the graph)."""
        if self.obeyed is None or not self._same_node(name):
            return False
        now, last = self._now, self._last_obeyed
        if now is not None and last is not None:
            return now - last > self.takeover_s
        return not self._look(self.obeyed)[1]

    def _may_take_over(self, name: str | None) -> bool:
        if self.obeyed is None:  # nobody obeyed yet: the named node, or the first writer
            return (not self.controller_node_name
                    or name_matches(self.controller_node_name, name))
        return self._restarted(name)

    def report(self) -> dict:
        """Figures for /diagnostics and the end-of-run report."""
        return {
            'controller': self.controller_name or ('' if self.obeyed is None else '(unnamed)'),
            'controller_node_name': self.controller_node_name,
            'controller_switches': self.switches,
            'last_takeover_wait_s': self.last_takeover_wait_s,
            'false_claims': self.false_claims,
            'stranger_publishers': len(self.strangers),
            'stranger_commands': self.stranger_commands,
            'strangers': [{'node': w.name or '(unknown)', 'gid': k.hex(), 'commands': w.commands,
                           'false_claim': w.false_claim}
                          for k, w in self.strangers.items()],
        }

    def stranger_names(self) -> str:
        """'name (n commands), ...' for a diagnostics value ('name claiming /x (n)' for a false
        sender claim); '' when there are none."""
        return ', '.join(f'{w.name or "(unknown)"}'
                         f'{f" claiming {w.false_claim}" if w.false_claim else ""} ({w.commands})'
                         for w in self.strangers.values())
