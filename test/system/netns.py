"""Linux network namespaces standing in for separate hosts (imported by test_two_hosts).

A :class:`Host` is a network namespace with its own interfaces, addresses and
routes: processes in two of them reach each other only over the veth link
between them, as two machines do over a network. :class:`Network` creates the
namespaces and links and removes every one of them in :meth:`Network.close`,
also after a setup that failed half-way. Creating namespaces needs root
(CAP_SYS_ADMIN); without it :class:`NetnsError` says so.

Nothing here asserts: helpers build the network, run children and probe it;
the tests make the assertions.
"""

from __future__ import annotations

import contextlib
import itertools
import json
import os
import pathlib
import secrets
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

#: Every namespace this module creates is named ``bm2h-<pid><random>-<role>``.
PREFIX = 'bm2h'

_TAGS = itertools.count()


class NetnsError(RuntimeError):
    """An ``ip`` command failed (most often: not root)."""


def ip(*args: str) -> str:
    """Run ``ip ARGS``; its stdout.

    Raises
    ------
    NetnsError
        ``ip`` is missing or exits non-zero; the message holds the command,
        its stderr and the effective uid.
    """
    cmd = ['ip', *args]
    try:
        out = subprocess.run(cmd, capture_output=True, text=True, timeout=30)
    except FileNotFoundError:
        msg = 'the iproute2 `ip` command is not installed (apt-get install iproute2)'
        raise NetnsError(msg) from None
    if out.returncode != 0:
        msg = (f'`{" ".join(cmd)}` failed ({out.returncode}): {out.stderr.strip()} '
               f'[network namespaces need root (CAP_SYS_ADMIN); running as uid '
               f'{os.geteuid()}]')
        raise NetnsError(msg)
    return out.stdout


@dataclass(frozen=True)
class Host:
    """One namespace seen as a machine: its interface towards the other host, and address."""

    netns: str
    ifname: str
    address: str

    def command(self, *argv: str) -> list[str]:
        """``argv`` run inside this host (``ip netns exec`` execs it: same pid, signals)."""
        return ['ip', 'netns', 'exec', self.netns, *argv]

    def link_bytes(self) -> tuple[int, int]:
        """(received, transmitted) bytes of the interface so far (its kernel counters)."""
        link = json.loads(ip('-n', self.netns, '-j', '-s', 'link', 'show', 'dev', self.ifname))
        stats = link[0]['stats64']
        return int(stats['rx']['bytes']), int(stats['tx']['bytes'])


class Network:
    """Namespaces and veth links of one test; :meth:`close` deletes them all."""

    def __init__(self) -> None:
        # pid (whose namespaces these are) + random (a stale name from a killed run
        # that had the same pid cannot collide) + a counter; interface names keep
        # within the kernel's 15 characters
        self.tag = f'{os.getpid()}{secrets.token_hex(2)}{next(_TAGS)}'
        self.namespaces: list[str] = []
        self._links = itertools.count()

    def namespace(self, role: str) -> str:
        """A new namespace with its loopback up (named after ``role``)."""
        name = f'{PREFIX}-{self.tag}-{role}'
        ip('netns', 'add', name)
        self.namespaces.append(name)
        ip('-n', name, 'link', 'set', 'lo', 'up')
        return name

    def link(self, netns_a: str, address_a: str, netns_b: str, address_b: str,
             prefix_len: int = 24) -> tuple[Host, Host]:
        """A veth pair created straight inside the two namespaces, addressed and up."""
        k = next(self._links)
        if_a, if_b = f'v{self.tag}{k}a', f'v{self.tag}{k}b'
        ip('link', 'add', if_a, 'netns', netns_a, 'type', 'veth',
           'peer', 'name', if_b, 'netns', netns_b)
        hosts = (Host(netns_a, if_a, address_a), Host(netns_b, if_b, address_b))
        for h in hosts:
            ip('-n', h.netns, 'addr', 'add', f'{h.address}/{prefix_len}', 'dev', h.ifname)
            ip('-n', h.netns, 'link', 'set', h.ifname, 'multicast', 'on', 'up')
        return hosts

    def close(self) -> None:
        """Delete every namespace (their veths go with them), after ending what runs there.

        The tests stop their children first (SIGINT); a process still inside a
        namespace here is one of theirs that did not stop, and gets SIGTERM,
        then SIGKILL. Every namespace is tried; the first failure is raised.
        """
        errors: list[str] = []
        for name in reversed(self.namespaces):
            try:
                _end_processes(name)
                ip('netns', 'delete', name)
            except NetnsError as exc:
                errors.append(str(exc))
        self.namespaces.clear()
        if errors:
            raise NetnsError('; '.join(errors))


def _end_processes(netns: str) -> None:
    for sig in (signal.SIGTERM, signal.SIGKILL):
        pids = [int(p) for p in ip('netns', 'pids', netns).split()]
        for pid in pids:
            with contextlib.suppress(ProcessLookupError):
                os.kill(pid, sig)
        deadline = time.monotonic() + 5.0
        while pids and time.monotonic() < deadline:
            time.sleep(0.1)
            pids = [int(p) for p in ip('netns', 'pids', netns).split()]
        if not pids:
            return


def two_hosts(net: Network) -> tuple[Host, Host]:
    """Two hosts on one link (10.77.0.1 and .2/24), multicast routed onto the link.

    SPDP (DDS participant discovery) multicasts to 239.255.0.1; the
    224.0.0.0/4 route sends any multicast a socket does not pin to an
    interface over the link too.
    """
    a, b = net.namespace('a'), net.namespace('b')
    hosts = net.link(a, '10.77.0.1', b, '10.77.0.2')
    for h in hosts:
        ip('-n', h.netns, 'route', 'add', '224.0.0.0/4', 'dev', h.ifname)
    return hosts


def routed_hosts(net: Network) -> tuple[Host, Host, Host]:
    """Two hosts on two subnets joined by a router; the router forwards no multicast.

    10.77.1.2 -- (10.77.1.1 router 10.77.2.1) -- 10.77.2.2. Linux forwards
    unicast with ``ip_forward`` but multicast only under a multicast routing
    daemon, which does not run: discovery must be unicast, as on a network
    without multicast. Returns (host a, host b, the router's side towards a).
    """
    a, r, b = net.namespace('a'), net.namespace('r'), net.namespace('b')
    host_a, router_a = net.link(a, '10.77.1.2', r, '10.77.1.1')
    host_b, _ = net.link(b, '10.77.2.2', r, '10.77.2.1')
    ip('-n', a, 'route', 'add', 'default', 'via', '10.77.1.1')
    ip('-n', b, 'route', 'add', 'default', 'via', '10.77.2.1')
    subprocess.run(['ip', 'netns', 'exec', r, 'sysctl', '-q', '-w', 'net.ipv4.ip_forward=1'],
                   check=True, timeout=30)
    return host_a, host_b, router_a


# ------------------------------------------------------------------- processes
class Process:
    """A child run inside a host: output to ``log``, or stdout lines kept in ``lines``.

    Stopped with SIGINT and waited on with a timeout (terminate, then kill,
    only past it), as ``support.Child``: both by ``support.stop_process``.
    """

    def __init__(self, host: Host, argv: Sequence[str], *, env: dict[str, str],
                 log: pathlib.Path, cwd: pathlib.Path, keep_lines: bool = False) -> None:
        self.log = log
        self.lines: list[str] = []
        self._log = open(log, 'w')  # noqa: SIM115 - closed in stop()
        stdout = subprocess.PIPE if keep_lines else self._log
        self.proc = subprocess.Popen(host.command(*argv), stdout=stdout, stderr=self._log,
                                     text=True, env=env, cwd=cwd)
        self._pump: threading.Thread | None = None
        if keep_lines:
            self._pump = threading.Thread(target=self._read, daemon=True)
            self._pump.start()

    def _read(self) -> None:
        assert self.proc.stdout is not None
        for line in self.proc.stdout:
            self.lines.append(line)

    def text(self) -> str:
        """What the child wrote to its log (stderr, and stdout unless kept as lines)."""
        if not self._log.closed:
            self._log.flush()
        return self.log.read_text(errors='replace')

    def stop(self, timeout_s: float = 15.0) -> int:
        """SIGINT, wait; the exit code (``support.stop_process``)."""
        # imported here: test_two_hosts.py also runs as the listener script, which
        # imports this module with only test/system (not test/) on sys.path
        from support import stop_process

        code = stop_process(self.proc, signal.SIGINT, timeout_s)
        if self._pump is not None:
            self._pump.join(timeout=5.0)
        self._log.close()
        return code


# ----------------------------------------------------------------------- probes
_RECEIVE = '''
import socket, struct, sys
group, port, local = sys.argv[1], int(sys.argv[2]), sys.argv[3]
s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
s.bind(('', port))
if int(group.split('.')[0]) in range(224, 240):
    s.setsockopt(socket.IPPROTO_IP, socket.IP_ADD_MEMBERSHIP,
                 socket.inet_aton(group) + socket.inet_aton(local))
s.settimeout(float(sys.argv[4]))
print('ready', flush=True)
try:
    s.recvfrom(100)
except TimeoutError:
    sys.exit(1)
'''

_SEND = '''
import socket, sys, time
dest, port, local = sys.argv[1], int(sys.argv[2]), sys.argv[3]
s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
s.setsockopt(socket.IPPROTO_IP, socket.IP_MULTICAST_IF, socket.inet_aton(local))
s.setsockopt(socket.IPPROTO_IP, socket.IP_MULTICAST_TTL, 8)
for _ in range(10):
    s.sendto(b'probe', (dest, port))
    time.sleep(0.1)
'''


def udp_reaches(sender: Host, receiver: Host, dest: str, port: int,
                timeout_s: float = 2.0) -> bool:
    """True when a UDP datagram ``sender`` sends to ``dest:port`` arrives at ``receiver``.

    ``dest`` is the receiver's address (unicast) or a multicast group, which the
    receiver joins on its interface; the sender pins multicast to its own
    interface with a TTL of 8 (enough for any router that would forward it).
    """
    recv = subprocess.Popen(receiver.command(sys.executable, '-c', _RECEIVE, dest, str(port),
                                             receiver.address, str(timeout_s)),
                            stdout=subprocess.PIPE, text=True)
    try:
        assert recv.stdout is not None
        if recv.stdout.readline().strip() != 'ready':
            return False
        subprocess.run(sender.command(sys.executable, '-c', _SEND, dest, str(port),
                                      sender.address), check=True, timeout=30)
        return recv.wait(timeout=timeout_s + 10) == 0
    finally:
        if recv.poll() is None:
            recv.kill()
            recv.wait()


def spdp_port(domain: int) -> int:
    """The UDP port of DDS participant discovery multicast (RTPS: 7400 + 250 domain)."""
    return 7400 + 250 * domain


def json_lines(lines: Sequence[str]) -> list[dict[str, Any]]:
    """The JSON objects among ``lines`` (anything else a child printed is skipped)."""
    out = []
    for line in list(lines):
        if line.startswith('{'):
            try:
                out.append(json.loads(line))
            except json.JSONDecodeError:
                continue  # a child's own output that happens to start with '{'
    return out
