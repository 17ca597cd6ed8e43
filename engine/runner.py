"""The tick loop: ticks the mission's tree at a fixed rate on the HAL's clock, switches to the
fallback mission when the primary says so, ends with a fault when the HAL's readings cannot be
trusted, and on every exit path stops the actuators and closes the trace."""

from __future__ import annotations

import contextlib
import dataclasses
import signal
from collections.abc import Iterator
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import py_trees

from ..hal.base import Hal
from ..hal.freshness import HalFault
from .blackboard import Blackboard
from .builder import BuiltTree, build_tree
from .context import Devices, RunContext, WorldModel
from .loader import Mission
from .registry import Status
from .trace import Trace


@dataclass
class RunResult:
    """How a run ended. `outcome` is success, failure, round_end, stopped (a signal or a request) or
    fault (the HAL's readings went stale or its link failed: `reason` says which)."""

    outcome: str
    reason: str
    ticks: int
    time_s: float
    mission: str
    switched_at_s: float | None = None
    blackboard: dict[str, Any] = field(default_factory=dict)

    @property
    def succeeded(self) -> bool:
        return self.outcome == "success"


class Engine:
    """Runs one mission (and its fallback chain) against a HAL."""

    def __init__(
        self,
        mission: Mission,
        hal: Hal,
        trace: Trace | None = None,
        rate_hz: float = 10.0,
        seed: int = 0,
        duration_s: float | None = None,
        prior_map: Any = None,
        on_tick: Any = None,
        watcher: Any = None,
    ):
        if rate_hz <= 0:
            raise ValueError("the tick rate must be positive")
        self.primary = mission
        self.hal = hal
        self.trace = trace
        self.period = 1.0 / rate_hz
        self.rng = np.random.default_rng(seed)
        self.prior_map = prior_map
        self.on_tick = on_tick  # called as on_tick(engine) after every tick: for observers (scoring, metrics)
        self.watcher = watcher  # a reload.MissionWatcher: saved edits replace the tree between ticks
        self.depth = 0  # how many fallback switches the run has made
        self.duration = duration_s if duration_s is not None else mission.round.duration_s
        self._stop_reason: str | None = None
        self.mission = mission
        self.built: BuiltTree | None = None
        self.board: Blackboard | None = None
        self.ctx: RunContext | None = None

    def request_stop(self, reason: str = "stop requested") -> None:
        """Ask the loop to stop after the current tick (safe to call from a signal handler)."""
        self._stop_reason = reason

    @contextlib.contextmanager
    def signals(self) -> Iterator[None]:
        """While inside, SIGINT and SIGTERM stop the run cleanly instead of killing it."""

        def handler(signum: int, _frame: Any) -> None:
            self.request_stop(signal.Signals(signum).name)

        previous = {s: signal.signal(s, handler) for s in (signal.SIGINT, signal.SIGTERM)}
        try:
            yield
        finally:
            for s, h in previous.items():
                signal.signal(s, h)

    def _start(
        self, mission: Mission, t: float, tick: int, carried: dict[str, Any], reload: dict[str, Any] | None = None
    ) -> None:
        self.mission = mission
        self.board = Blackboard(mission.keys.values())
        for key, value in carried.items():
            decl = self.board.decls.get(key)
            if decl is not None and not decl.builtin:
                self.board.set(key, value)
        if self.ctx is None:
            self.ctx = RunContext(
                self.board,
                self.hal.clock,
                profile=mission.robot,
                devices=Devices.of(self.hal.devices),
                world=WorldModel(),
                trace=self.trace,
                rng=self.rng,
                params=mission.params,
                prior_map=self.prior_map,
            )
        else:  # a switch: the world model, the tick and its readings carry over
            self.ctx = dataclasses.replace(
                self.ctx, blackboard=self.board, profile=mission.robot, params=mission.params
            )
        self.built = build_tree(mission.tree, self.ctx)
        self.built.root.setup_with_descendants()
        if self.trace is not None:
            self.trace.tree(t, mission.name, self.built)
            if reload is not None:
                self.trace.event(t, tick, "reload", mission=mission.name, **reload)
            else:
                self.trace.event(t, tick, "start", mission=mission.name, file=mission.display)
                self.trace.log(t, "info", f"mission {mission.name} started", "engine")

    def run(self) -> RunResult:
        clock = self.hal.clock
        t0 = clock.now()
        tick = 0
        skipped = 0  # ticks not run while the HAL was waiting for its link: the schedule keeps the wall's pace
        paused: str | None = None
        outcome, reason, switched = "stopped", "", None
        try:
            self._start(self.primary, 0.0, 0, {})
            while True:
                elapsed = clock.now() - t0
                if self._stop_reason is not None:
                    outcome, reason = "stopped", self._stop_reason
                    break
                fault = self.hal.health()
                if fault is not None:
                    outcome, reason = "fault", fault
                    break
                if elapsed >= self.duration - 1e-9:
                    outcome, reason = "round_end", f"the round's {self.duration:g} s are over"
                    break
                waiting = self.hal.waiting()
                if waiting is not None or paused is not None:
                    paused = self._pause(elapsed, tick, waiting, paused)
                    if paused is not None:
                        skipped += 1
                        clock.sleep_until(t0 + (tick + skipped) * self.period)
                        continue
                if self.watcher is not None:
                    change = self.watcher.poll()
                    if change is not None:
                        self._reload(change, elapsed, tick)
                assert self.board is not None and self.built is not None
                values = self.board.values
                remaining = self.duration - elapsed
                # The clock keys change every tick and are derivable from the trace's timestamps,
                # so they are written directly, not recorded as changes; deploy_due is recorded.
                values["tick"] = tick
                values["round_elapsed_s"] = elapsed
                values["round_remaining_s"] = remaining
                self.board.set("deploy_due", remaining <= self.mission.round.deploy_before_end_s)
                assert self.ctx is not None
                self.ctx.tick = tick
                ticked = self.built.tick(record=self.trace is not None)
                if self.trace is not None:
                    changes = self.board.take_changes()
                    self.trace.tick(elapsed, tick, self.built, changes, self.board.decls, ticked=ticked)
                if self.on_tick is not None:
                    self.on_tick(self)
                status = self.built.root.status
                fb = self.mission.fallback
                if fb is not None and self._should_switch(fb, status, values):
                    why = "root failed" if status == Status.FAILURE else f"condition '{fb.when.text}' held"
                    self._halt(elapsed, tick)
                    carried = self.board.carried()
                    if self.trace is not None:
                        self.trace.event(
                            elapsed,
                            tick,
                            "switch",
                            frm=self.mission.name,
                            to=fb.mission.name,
                            why=why,
                            carried=carried,
                        )
                    switched = elapsed if switched is None else switched
                    self.depth += 1
                    self._start(fb.mission, elapsed, tick, carried)
                elif status == Status.SUCCESS:
                    outcome, reason = "success", "the mission's root succeeded"
                    tick += 1
                    break
                elif status == Status.FAILURE:
                    outcome, reason = "failure", "the mission's root failed"
                    tick += 1
                    break
                tick += 1
                clock.sleep_until(t0 + (tick + skipped) * self.period)
        except HalFault as exc:
            outcome, reason = "fault", str(exc)
        except BaseException as exc:
            outcome, reason = "stopped", f"{type(exc).__name__}: {exc}"
            raise
        finally:
            self._finish(clock.now() - t0, tick, outcome, reason)
        return RunResult(
            outcome,
            reason,
            tick,
            elapsed,
            self.mission.name,
            switched,
            dict(self.board.values) if self.board else {},
        )

    def _reload(self, change: Any, t: float, tick: int) -> None:
        """Put a saved edit's tree in place of the running one, or report why it was refused."""
        assert self.ctx is not None and self.board is not None
        where = ", ".join(change.changed) or "the mission"
        target = change.mission
        for _ in range(self.depth if target is not None else 0):
            target = target.fallback.mission if target and target.fallback else None
        if change.error is not None or target is None:
            problems = (
                [d.format() for d in change.error.diagnostics]
                if change.error is not None
                else [f"the edited mission has no fallback at depth {self.depth}, where the run is"]
            )
            self.ctx.log("error", f"reload refused ({where}), the running tree carries on: {problems[0]}", "reload")
            if self.trace is not None:
                self.trace.event(t, tick, "reload_refused", files=change.changed, sha256=change.digest, errors=problems)
            return
        self._halt(t, tick)  # running leaves are halted: the drive stops for this tick
        self.hal.stop_all()
        old = {k: d.type for k, d in self.board.decls.items() if not d.builtin}
        new = {k.name: k.type for k in target.keys.values() if not k.builtin}
        removed, added = sorted(old.keys() - new.keys()), sorted(new.keys() - old.keys())
        retyped = sorted(k for k in old.keys() & new.keys() if old[k] != new[k])
        carried = {k: v for k, v in self.board.values.items() if k in new and old.get(k) == new[k]}
        info = {
            "files": change.changed,
            "sha256": change.digest,
            "removed_keys": removed,
            "added_keys": added,
            "retyped_keys": retyped,
        }
        self._start(target, t, tick, carried, reload=info)
        said = f"reloaded {where} (sha256 {change.digest[:12]})"
        if removed:
            said += "; blackboard keys dropped: " + ", ".join(removed)
        if added:
            said += "; new keys at their defaults: " + ", ".join(added)
        if retyped:
            said += "; keys of a new type, at their defaults: " + ", ".join(retyped)
        self.ctx.log("warning" if removed or retyped else "info", said, "reload")

    def _pause(self, t: float, tick: int, waiting: str | None, paused: str | None) -> str | None:
        """Enter, stay in or leave the pause while the HAL waits for its link; returns the new state."""
        if waiting is not None and paused is None:
            problems = self.hal.stop_all()
            if self.trace is not None:
                extra = {"stop_problems": problems} if problems else {}
                self.trace.event(t, tick, "pause", reason=waiting, **extra)
        elif waiting is None and paused is not None and self.trace is not None:
            self.trace.event(t, tick, "resume", after=paused)
        return waiting

    def _finish(self, t: float, tick: int, outcome: str, reason: str) -> None:
        """Halt the tree, stop every actuator and close the trace: each step runs even if one before raised."""
        problems: list[str] = []
        try:
            self._halt(t, tick)
        except Exception as exc:
            problems.append(f"halting the tree: {type(exc).__name__}: {exc}")
        try:
            problems += self.hal.stop_all()
        except Exception as exc:
            problems.append(f"stopping the actuators: {type(exc).__name__}: {exc}")
        if self.trace is None:
            return
        try:
            if outcome == "fault":
                self.trace.event(t, tick, "fault", reason=reason)
            extra = {"stop_problems": problems} if problems else {}
            self.trace.event(t, tick, "stop", outcome=outcome, reason=reason, **extra)
        finally:
            self.trace.close()

    def _should_switch(self, fb: Any, status: Status, values: dict[str, Any]) -> bool:
        if status == Status.FAILURE and fb.on_failure:
            return True
        if fb.when is None:
            return False
        try:
            return bool(fb.when(values))
        except Exception as exc:
            assert self.ctx is not None
            self.ctx.log("error", f"fallback condition '{fb.when.text}': {type(exc).__name__}: {exc}")
            return False

    def _halt(self, t: float, tick: int) -> None:
        """Halt the tree (every running node gets `terminate(INVALID)`) and trace what that changed."""
        if self.built is None or self.built.root.status != Status.RUNNING:
            return
        self.built.root.stop(py_trees.common.Status.INVALID)
        if self.trace is not None and self.board is not None:
            self.trace.tick(t, tick, self.built, self.board.take_changes(), self.board.decls, halt=True)
