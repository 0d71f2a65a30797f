"""Service calls to other nodes that never wait on a node that stopped answering.

`NodeCalls` calls the services of nodes known by role ('plant' → '/plant'): Trigger services,
SetParametersAtomically and GetParameters. While it waits for an answer it looks, every
`stall_s()` seconds, whether the node still answers a get_parameters ping within PING_S; one
that does not raises NodeLostError naming it, and any call gives up after SERVICE_TIMEOUT_S.
The futures are completed by the node's executor, spun on another thread.
"""

import threading
import time

from rcl_interfaces.srv import GetParameters, SetParametersAtomically
from rclpy.parameter import parameter_value_to_python
from std_srvs.srv import Trigger

PING_S = 1.5  # wait for a node's get_parameters answer before it counts as not answering [s]
SERVICE_TIMEOUT_S = 10.0  # longest wait for a service answer from a node that answers pings
MATCH_POLL_S = 0.05  # how often a client made just now looks whether its service is matched [s]


class CallError(RuntimeError):
    """A node refused a call or did not answer it."""


class NodeLostError(CallError):
    """A node stopped answering."""


class NodeCalls:
    """Calls to the nodes `names` ({role: fully qualified name}) from `node`.

    `stall_s()` [s] is how long an answer is waited for before the node is pinged,
    `check_signals()` is called while waiting (it may raise), and `activity()` says what is
    being done, for messages.
    """

    def __init__(self, node, names, stall_s, check_signals, activity):
        self.names = dict(names)
        self._node = node
        self._stall_s, self._check_signals, self._activity = stall_s, check_signals, activity
        self._clients = {}
        self._ping = {role: self._client(role, GetParameters, 'get_parameters')
                      for role in self.names}

    def _client(self, role, kind, service):
        key = (role, service)
        if key not in self._clients:
            self._clients[key] = self._node.create_client(kind, f'{self.names[role]}/{service}')
        return self._clients[key]

    def clients(self, role, kinds):
        """The clients of `role` for {service: srv type} (made now if new)."""
        return [self._client(role, kind, service) for service, kind in kinds.items()]

    def ping(self, roles):
        """Send a get_parameters ping to each node of `roles`: {role: its future}."""
        return {role: self._ping[role].call_async(GetParameters.Request(names=['use_sim_time']))
                for role in roles}

    def unanswered(self, pings):
        """The roles of `pings` (from ping()) with no answer yet; their requests are dropped."""
        silent = [role for role, future in pings.items() if not future.done()]
        for role in silent:
            self._ping[role].remove_pending_request(pings[role])
        return silent

    def raise_lost(self, silent, waited):
        """NodeLostError naming the nodes of `silent`, if any (after `waited`)."""
        if silent:
            who = ' and the '.join(f'{role} ({self.names[role]})' for role in silent)
            raise NodeLostError(
                f'the {who} stopped answering {self._activity()}: {waited}, and no answer to '
                f'get_parameters within {PING_S:g} s; the trial is not recorded')

    def check_alive(self, roles, waited):
        """Raise NodeLostError naming the nodes of `roles` that do not answer (after `waited`)."""
        pings = self.ping(roles)
        deadline = time.monotonic() + PING_S
        while time.monotonic() < deadline and not all(f.done() for f in pings.values()):
            time.sleep(0.01)
        self.raise_lost(self.unanswered(pings), waited)

    def wait(self, future, what, role):
        """The result of `future`, a call to `role`'s node; CallError if none comes."""
        done = threading.Event()
        future.add_done_callback(lambda _: done.set())
        start = time.monotonic()
        while not done.wait(self._stall_s()):
            self._check_signals()
            waited = time.monotonic() - start
            self.check_alive((role,), f'{what}: no answer for {waited:.1f} s')
            if waited >= SERVICE_TIMEOUT_S:
                raise CallError(f'{what}: no answer within {SERVICE_TIMEOUT_S:g} s '
                                f'{self._activity()}')
        return future.result()

    def call(self, client, request, what, role):
        """The response of `role`'s node to `request` on `client`, sent once it is matched.

        A request sent before the client has discovered the service is lost (the answer never
        comes), so a client made just now waits for it, at most SERVICE_TIMEOUT_S.
        """
        deadline = time.monotonic() + SERVICE_TIMEOUT_S
        while not client.service_is_ready():  # (rclpy's wait_for_service sleeps 0.25 s a look)
            self._check_signals()
            time.sleep(MATCH_POLL_S)
            if time.monotonic() >= deadline:
                raise CallError(f'{what}: no service {client.srv_name} within '
                                f'{SERVICE_TIMEOUT_S:g} s {self._activity()}')
        return self.wait(client.call_async(request), what, role)

    def trigger(self, role, service, what):
        """Call std_srvs/Trigger `service` of `role`; (success, message)."""
        response = self.call(self._client(role, Trigger, service), Trigger.Request(), what, role)
        return response.success, response.message

    def set_atomically(self, role, parameters, what):
        """SetParametersAtomically of rclpy `parameters` on `role`; CallError if refused."""
        request = SetParametersAtomically.Request(
            parameters=[p.to_parameter_msg() for p in parameters])
        client = self._client(role, SetParametersAtomically, 'set_parameters_atomically')
        result = self.call(client, request, what, role).result
        if not result.successful:
            raise CallError(f'{what} refused: {result.reason}')

    def get(self, role, names, what):
        """{name: value} of `role`'s parameters `names` (None for an unset one)."""
        response = self.call(self._ping[role], GetParameters.Request(names=list(names)), what,
                             role)
        return {n: parameter_value_to_python(v) for n, v in zip(names, response.values)}
