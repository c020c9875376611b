"""The lifecycle manager of `glocdiff bringup`, as nav2_lifecycle_manager does it: the managed
nodes are configured and activated in the graph's order; every `heartbeat_period` each active
node is asked its state (lifecycle_msgs GetState), and one that does not answer within
`heartbeat_timeout` is failed, as a broken bond is in Nav2. The supervisor (tools/bringup.py)
decides what a failure does: deactivate the others, respawn, stop."""
from __future__ import annotations

import time

from lifecycle_msgs.msg import State, Transition
from lifecycle_msgs.srv import ChangeState, GetState

_LABELS = {State.PRIMARY_STATE_UNCONFIGURED: "unconfigured", State.PRIMARY_STATE_INACTIVE: "inactive",
           State.PRIMARY_STATE_ACTIVE: "active", State.PRIMARY_STATE_FINALIZED: "finalized"}

LATE_WINDOW = 30.0    # s after a deactivate that did not answer in time, within which it may still arrive


class LifecycleManager:
    def __init__(self, node, names, heartbeat_period: float = 0.5, heartbeat_timeout: float = 4.0,
                 transition_timeout: float = 60.0, log=print):
        self.node, self.names = node, list(names)
        self.heartbeat_period, self.heartbeat_timeout = float(heartbeat_period), float(heartbeat_timeout)
        self.transition_timeout, self.log = float(transition_timeout), log
        self.active: set[str] = set()
        self._change = {n: node.create_client(ChangeState, f"/{n}/change_state") for n in self.names}
        self._get = {n: node.create_client(GetState, f"/{n}/get_state") for n in self.names}
        self._pending: dict = {}        # name -> (future, sent at)
        self._late: dict = {}           # name -> until when a late deactivate may still reach it
        self._next_beat = 0.0

    # -- calls -----------------------------------------------------------------------------
    @staticmethod
    def _wait(future, timeout: float):
        deadline = time.monotonic() + timeout
        while not future.done():
            if time.monotonic() > deadline:
                return None
            time.sleep(0.01)
        return future.result()

    def wait_for(self, name: str, timeout: float) -> bool:
        """Until the node's lifecycle services are up (a process just started)."""
        deadline = time.monotonic() + timeout
        while not (self._change[name].service_is_ready() and self._get[name].service_is_ready()):
            if time.monotonic() > deadline:
                return False
            time.sleep(0.05)
        return True

    def state(self, name: str, timeout: float = 5.0) -> str | None:
        response = self._wait(self._get[name].call_async(GetState.Request()), timeout)
        return None if response is None else _LABELS.get(response.current_state.id, response.current_state.label)

    def change(self, name: str, transition: int, timeout: float | None = None) -> bool:
        response = self._wait(self._request(name, transition), timeout or self.transition_timeout)
        return bool(response is not None and response.success)

    def _request(self, name: str, transition: int):
        """A ChangeState call under way (a future)."""
        request = ChangeState.Request()
        request.transition.id = transition
        return self._change[name].call_async(request)

    # -- in order --------------------------------------------------------------------------
    def bring_up(self, names=None, timeout: float | None = None, alive=None) -> str | None:
        """Configure (where unconfigured) and activate each node in order. Returns the name of
        the first that failed (its log says why), None when all are active. alive(name): False
        once its process has exited (not waited for then)."""
        for name in names if names is not None else self.names:
            # asked until it answers: a node just (re)started may still be loading, and a dead
            # one's services can look ready until DDS notices it is gone
            limit = timeout or self.transition_timeout
            deadline, state = time.monotonic() + limit, None
            while state is None and time.monotonic() < deadline:
                if alive is not None and not alive(name):
                    self.log(f"{name}: its process exited")
                    return name
                if self.wait_for(name, min(1.0, max(0.0, deadline - time.monotonic()))):
                    state = self.state(name, timeout=min(2.0, max(0.1, deadline - time.monotonic())))
            if state is None:
                self.log(f"{name}: its lifecycle services did not answer within {limit:g} s")
                return name
            if state == "unconfigured":
                if not self.change(name, Transition.TRANSITION_CONFIGURE, timeout):
                    self.log(f"{name}: configure failed")
                    return name
                state = "inactive"
            if state == "inactive":
                if not self.change(name, Transition.TRANSITION_ACTIVATE, timeout):
                    self.log(f"{name}: activate failed")
                    return name
            elif state != "active":
                self.log(f"{name}: cannot be brought up from state {state}")
                return name
            self.active.add(name)
            self._pending.pop(name, None)
            self.log(f"{name}: active")
        return None

    def take_down(self, names=None, timeout: float = 2.0) -> list[str]:
        """Deactivate the active ones of `names`, all at once (the controller's zero must not
        wait for the others), then wait for each answer, the last in the order first.
        Returns the names deactivated."""
        down = list(reversed([n for n in (names if names is not None else self.names) if n in self.active]))
        requests = {}
        for name in down:
            self.active.discard(name)
            self._pending.pop(name, None)
            requests[name] = self._request(name, Transition.TRANSITION_DEACTIVATE)
        done, deadline = [], time.monotonic() + timeout
        for name in down:
            response = self._wait(requests[name], max(0.0, deadline - time.monotonic()))
            if response is not None and response.success:
                done.append(name)
                self.log(f"{name}: inactive")
            else:
                self._late[name] = time.monotonic() + LATE_WINDOW
                self.log(f"{name}: did not answer deactivate within {timeout:g} s")
        return done

    def forget(self, name: str):
        """A node whose process is gone: no longer active, no heartbeat."""
        self.active.discard(name)
        self._pending.pop(name, None)

    # -- heartbeat -------------------------------------------------------------------------
    def _reactivate_if_inactive(self, name: str, response):
        """A node whose deactivate did not answer in time, brought back up since, may take that
        deactivate after (it was queued): found inactive within LATE_WINDOW s of it, it is
        activated again (not waited for). A node deactivated by hand stays so."""
        deadline = self._late.get(name)
        if deadline is None:
            return
        if time.monotonic() > deadline:
            del self._late[name]
        elif (name in self.active and response is not None
              and response.current_state.id == State.PRIMARY_STATE_INACTIVE):
            del self._late[name]
            self.log(f"{name}: its late deactivate arrived; activating it again")
            self._request(name, Transition.TRANSITION_ACTIVATE)

    def unresponsive(self) -> list[str]:
        """Active nodes that have not answered a GetState for heartbeat_timeout s; sends the
        next heartbeat every heartbeat_period s. Call it often (it never blocks)."""
        now = time.monotonic()
        failed = []
        for name, (future, sent) in list(self._pending.items()):
            if future.done():
                del self._pending[name]
                self._reactivate_if_inactive(name, future.result())
            elif now - sent > self.heartbeat_timeout:
                failed.append(name)
        if now >= self._next_beat:
            self._next_beat = now + self.heartbeat_period
            for name in self.active:
                if name not in self._pending:
                    self._pending[name] = (self._get[name].call_async(GetState.Request()), now)
        return failed
