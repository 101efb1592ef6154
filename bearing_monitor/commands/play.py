"""``bearing-monitor play BAG``: publish a bag's messages with their recorded timing.

The stored CDR bytes are published as they are (``Publisher.publish(bytes)``),
each at ``start + (log_time - first_log_time) / rate``. Every topic gets a
publisher with the reliability and durability of the first offered QoS
profile recorded for it (so ``/bearing/rig`` is again transient local and
reaches late subscribers). ``--clock`` publishes ``/clock`` (bag time) at
``--clock-hz`` and before each message, for nodes run with
``use_sim_time:=true``.
"""

from __future__ import annotations

import argparse
import math
import sys
import time

from bearing_monitor.commands._signals import stop_on_signals
from bearing_monitor.errors import ConfigError, InputError


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``bearing-monitor play``."""
    parser.add_argument('bag', metavar='BAG', help='bag folder (or .mcap file)')
    parser.add_argument('--rate', type=float, default=1.0, metavar='R',
                        help='playback speed factor, 0.001..1000 (default 1.0)')
    parser.add_argument('--loop', action='store_true', help='play again and again until stopped')
    parser.add_argument('--clock', action='store_true',
                        help='publish /clock with the bag time (for use_sim_time)')
    parser.add_argument('--clock-hz', type=float, default=40.0, metavar='HZ',
                        help='/clock rate when --clock is given (default 40)')
    parser.add_argument('--topics', nargs='+', metavar='TOPIC',
                        help='play only these topics (default: all)')
    parser.add_argument('--delay', type=float, default=1.0, metavar='S',
                        help='wait S seconds (0..3600) after creating the publishers, so '
                             'that subscribers discover them (default 1.0)')
    parser.add_argument('--wait-for-subscribers', type=int, default=0, metavar='N',
                        help='before playing, wait (up to 60 s) until N subscriptions in '
                             'all are matched to the played topics, e.g. 3 for the envelope '
                             'node (accel, rig) and the diagnosis node (rig)')


def _qos(profile: dict | None):
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

    profile = profile or {}
    durability = (DurabilityPolicy.TRANSIENT_LOCAL
                  if profile.get('durability') in ('transient_local', 1)
                  else DurabilityPolicy.VOLATILE)
    reliability = (ReliabilityPolicy.BEST_EFFORT
                   if profile.get('reliability') in ('best_effort', 2)
                   else ReliabilityPolicy.RELIABLE)
    # A latched topic keeps only its latest value for late joiners; streams
    # keep a deep history so a slow subscriber is not starved.
    depth = 1 if durability == DurabilityPolicy.TRANSIENT_LOCAL else 1000
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth, reliability=reliability,
                      durability=durability)


#: Accepted --rate: a 4 s bag at the lowest rate still plays in about an hour.
RATE_RANGE = (0.001, 1000.0)
#: Longest --delay, s.
MAX_DELAY_S = 3600.0


def run(args: argparse.Namespace) -> int:
    """Play the bag (once, or until SIGINT with --loop); returns 0."""
    if not (math.isfinite(args.rate) and RATE_RANGE[0] <= args.rate <= RATE_RANGE[1]):
        msg = f'--rate must be in [{RATE_RANGE[0]:g}, {RATE_RANGE[1]:g}] (got {args.rate})'
        raise ConfigError(msg)
    if not (math.isfinite(args.clock_hz) and args.clock_hz > 0):
        msg = f'--clock-hz must be positive (got {args.clock_hz})'
        raise ConfigError(msg)
    if not (math.isfinite(args.delay) and 0 <= args.delay <= MAX_DELAY_S):
        msg = f'--delay must be in [0, {MAX_DELAY_S:g}] seconds (got {args.delay})'
        raise ConfigError(msg)
    if args.wait_for_subscribers < 0:
        msg = f'--wait-for-subscribers must be >= 0 (got {args.wait_for_subscribers})'
        raise ConfigError(msg)

    from bearing_monitor.bag.reader import open_bag, repair_hint
    from bearing_monitor.commands.record import _msg_class

    bag = open_bag(args.bag)
    # A first pass finds damage and the time origin without holding the bag in
    # memory; playback then streams it (an hour at 4 x 10 kHz is 0.6 GB).
    bag.scan()
    if bag.problems:
        more = f' (and {len(bag.problems) - 1} more)' if len(bag.problems) > 1 else ''
        msg = f'{bag.problems[0]}{more}; {repair_hint(args.bag)}'
        raise InputError(msg)
    missing = [t for t in args.topics or () if t not in bag.topics]
    if missing:
        msg = (f'{bag.path}: no topic {" ".join(missing)} in the bag (it has '
               f'{" ".join(sorted(bag.topics)) or "none"})')
        raise InputError(msg)
    topics = {name: t for name, t in bag.topics.items()
              if t.message_count and (not args.topics or name in args.topics)}
    if not topics:
        what = f' on {" ".join(args.topics)}' if args.topics else ''
        msg = f'{bag.path}: empty bag, no messages{what} to play'
        raise InputError(msg)
    # Times are relative to the bag's start (as ros2 bag play does), also when
    # only some topics are played.
    first = bag.time_range_ns[0]

    import rclpy
    from rclpy.duration import Duration
    from rclpy.signals import SignalHandlerOptions

    stop = stop_on_signals()
    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
    node = rclpy.create_node('bearing_monitor_player')
    publishers = {}
    for name in sorted(topics):
        info = topics[name]
        try:
            cls = _msg_class(info.msgtype)
        except (ImportError, AttributeError, ValueError):
            print(f'play: {name} has type {info.msgtype!r}, which is not installed here; '
                  'skipped', file=sys.stderr)
            continue
        publishers[name] = node.create_publisher(
            cls, name, _qos(info.qos_profiles[0] if info.qos_profiles else None))
    clock_pub = None
    if args.clock:
        from rosgraph_msgs.msg import Clock

        clock_pub = node.create_publisher(Clock, '/clock', 10)

    def publish_clock(bag_ns: int) -> None:
        if clock_pub is None:
            return
        msg = Clock()
        msg.clock.sec, msg.clock.nanosec = divmod(int(bag_ns), 1_000_000_000)
        clock_pub.publish(msg)

    sent = 0
    try:
        deadline = time.monotonic() + 60.0
        while (not stop['flag'] and time.monotonic() < deadline
               and sum(p.get_subscription_count() for p in publishers.values())
               < args.wait_for_subscribers):
            time.sleep(0.02)
        matched = sum(p.get_subscription_count() for p in publishers.values())
        if matched < args.wait_for_subscribers:
            msg = (f'only {matched} of {args.wait_for_subscribers} subscriptions matched '
                   'within 60 s')
            raise InputError(msg)
        deadline = time.monotonic() + args.delay
        while not stop['flag'] and time.monotonic() < deadline:
            time.sleep(0.02)
        while not stop['flag']:
            start = time.monotonic()
            next_clock = start
            for m in bag.messages(topics):
                due = start + (m.log_time_ns - first) / 1e9 / args.rate
                while not stop['flag']:
                    now = time.monotonic()
                    if clock_pub is not None and now >= next_clock:
                        # Bag time runs with the wall clock but never past the
                        # next message, so /clock stays monotonic and inside
                        # the bag even when a wake-up comes late.
                        publish_clock(min(first + int((now - start) * args.rate * 1e9),
                                          m.log_time_ns))
                        next_clock = now + 1.0 / args.clock_hz
                    if now >= due:
                        break
                    wake = min(due, next_clock) if clock_pub is not None else due
                    time.sleep(max(0.0, min(wake - now, 0.05)))
                if stop['flag']:
                    break
                publish_clock(m.log_time_ns)
                pub = publishers.get(m.topic)
                if pub is not None:
                    pub.publish(m.data)
                    sent += 1
            if not args.loop:
                break
        # Reliable writers hand the last samples over before the node goes away.
        for pub in publishers.values():
            if stop['flag']:
                break
            pub.wait_for_all_acked(Duration(seconds=5))
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    print(f'play: published {sent} messages from {bag.path}', file=sys.stderr)
    return 0
