"""``ros2 topic``: list, info, type, echo, hz, pub."""

import argparse
import math
import time

import yaml

from . import common
from .common import CliNode
from .msgconv import (get_message, message_to_csv, message_to_yaml, set_message_fields)

DEFAULT_TRUNCATE_LENGTH = 128
DEFAULT_WINDOW_SIZE = 10000
_UNKNOWN_NODE = '_NODE_NAME_UNKNOWN_'  # rmw's name for an endpoint whose node is not known yet


# --------------------------------------------------------------------------- graph helpers
def get_topic_names_and_types(node, include_hidden_topics=False):
    from rclpy.topic_or_service_is_hidden import topic_or_service_is_hidden
    names_and_types = node.get_topic_names_and_types()
    if not include_hidden_topics:
        names_and_types = [(n, t) for (n, t) in names_and_types
                           if not topic_or_service_is_hidden(n)]
    return names_and_types


def _expand(node, topic):
    import rclpy
    from rclpy.expand_topic_name import expand_topic_name
    from rclpy.validate_full_topic_name import validate_full_topic_name
    try:
        expanded = expand_topic_name(topic, node.get_name(), node.get_namespace())
    except ValueError as e:
        raise RuntimeError(e)
    try:
        validate_full_topic_name(expanded)
    except rclpy.exceptions.InvalidTopicNameException as e:
        raise RuntimeError(e)
    return expanded


def _msg_class_from_graph(node, topic, include_hidden_topics):
    expanded = _expand(node, topic)
    for name, types in get_topic_names_and_types(node, include_hidden_topics):
        if name == expanded:
            if len(types) > 1:
                raise RuntimeError(
                    "Cannot echo topic '%s', as it contains more than one type: [%s]"
                    % (topic, ', '.join(types)))
            message_type = types[0]
            break
    else:
        return None
    try:
        return get_message(message_type)
    except (AttributeError, ModuleNotFoundError, ValueError):
        raise RuntimeError("The message type '%s' is invalid" % message_type)


def get_msg_class(cli, topic, blocking=False, include_hidden_topics=False):
    """The message class of ``topic`` from the graph (WARNING and maybe wait if unknown).

    Looks for up to the discovery grace before the WARNING (see common.DISCOVERY_GRACE)."""
    msg_class = cli.wait_for(
        lambda: _msg_class_from_graph(cli.node, topic, include_hidden_topics),
        cli.grace_left())
    if msg_class is not None:
        return msg_class
    print('WARNING: topic [%s] does not appear to be published yet' % topic)
    while blocking and cli.ok():
        cli.spin_for(0.1)
        msg_class = _msg_class_from_graph(cli.node, topic, include_hidden_topics)
        if msg_class is not None:
            return msg_class
    return None


def _message_type_or_error(identifier):
    try:
        return get_message(identifier)
    except (AttributeError, ModuleNotFoundError, ValueError):
        raise RuntimeError('The passed message type is invalid')


# --------------------------------------------------------------------------- list
def _list(args):
    with CliNode(args) as cli:
        cli.wait_for(cli.others_known, cli.grace_left())
        names_and_types = get_topic_names_and_types(
            cli.node, include_hidden_topics=args.include_hidden_topics)
        info = []
        for name, types in names_and_types:
            if args.verbose:
                info.append((name, types, cli.node.count_publishers(name),
                             cli.node.count_subscribers(name)))
            else:
                info.append((name, types, 0, 0))
    if args.count_topics:
        print(len(names_and_types))
    elif names_and_types:
        if args.verbose:
            print(_verbose_block(info, True))
            print(_verbose_block(info, False))
        else:
            for name, types, _, _ in info:
                print(f'{name} [{", ".join(types)}]' if args.show_types else name)


def _verbose_block(info, publishers):
    text = ('Published' if publishers else 'Subscribed') + ' topics:\n'
    for name, types, pubs, subs in info:
        count = pubs if publishers else subs
        if count:
            what = 'publisher' if publishers else 'subscriber'
            text += f' * {name} [{", ".join(types)}] {count} {what}{"s" if count > 1 else ""}\n'
    return text


# --------------------------------------------------------------------------- info / type
def _find_types(cli, topic):
    """The types of ``topic`` (looking up to the discovery grace), or None."""
    def lookup():
        for name, types in get_topic_names_and_types(cli.node, include_hidden_topics=True):
            if name == topic:
                return types
        return None
    return cli.wait_for(lookup, cli.grace_left())


def _info(args):
    with CliNode(args) as cli:
        node = cli.node
        topic = args.topic_name
        types = _find_types(cli, topic)
        if types is None:
            return "Unknown topic '%s'" % topic
        end = '\n\n' if args.verbose else '\n'
        if args.verbose:
            # Endpoints are known before their nodes' names (which come with the
            # ros_discovery_info topic); give the names the rest of the discovery grace.
            cli.wait_for(lambda: _UNKNOWN_NODE not in (
                [e.node_name for e in node.get_publishers_info_by_topic(topic)]
                + [e.node_name for e in node.get_subscriptions_info_by_topic(topic)]),
                cli.grace_left())
        print('Type: %s' % (types[0] if len(types) == 1 else types), end=end)
        print('Publisher count: %d' % node.count_publishers(topic), end=end)
        if args.verbose:
            for endpoint in node.get_publishers_info_by_topic(topic):
                print(endpoint, end=end)
        print('Subscription count: %d' % node.count_subscribers(topic), end=end)
        if args.verbose:
            for endpoint in node.get_subscriptions_info_by_topic(topic):
                print(endpoint, end=end)


def _type(args):
    with CliNode(args) as cli:
        types = _find_types(cli, args.topic_name)
    if types is None:
        return 1
    for t in types:
        print(t)


# --------------------------------------------------------------------------- echo
def choose_qos(node, args):
    """ros2cli's QoS for echo: explicit --qos-* options, else adapted to the publishers."""
    from rclpy.qos import QoSDurabilityPolicy, QoSPresetProfiles, QoSReliabilityPolicy
    if common.qos_args_given(args):
        return common.configure_qos(
            QoSPresetProfiles.get_from_short_key(args.qos_profile), args)
    profile = QoSPresetProfiles.get_from_short_key(args.qos_profile)
    publishers = node.get_publishers_info_by_topic(args.topic_name)
    if not publishers:
        return profile
    reliable = sum(p.qos_profile.reliability == QoSReliabilityPolicy.RELIABLE
                   for p in publishers)
    transient = sum(p.qos_profile.durability == QoSDurabilityPolicy.TRANSIENT_LOCAL
                    for p in publishers)
    if reliable == len(publishers):
        profile.reliability = QoSReliabilityPolicy.RELIABLE
    else:
        if reliable > 0:
            print('Some, but not all, publishers are offering '
                  'QoSReliabilityPolicy.RELIABLE. Falling back to '
                  'QoSReliabilityPolicy.BEST_EFFORT as it will connect '
                  'to all publishers')
        profile.reliability = QoSReliabilityPolicy.BEST_EFFORT
    if transient == len(publishers):
        profile.durability = QoSDurabilityPolicy.TRANSIENT_LOCAL
    else:
        if transient > 0:
            print('Some, but not all, publishers are offering '
                  'QoSDurabilityPolicy.TRANSIENT_LOCAL. Falling back to '
                  'QoSDurabilityPolicy.VOLATILE as it will connect '
                  'to all publishers')
        profile.durability = QoSDurabilityPolicy.VOLATILE
    return profile


def _make_filter(expr):
    code = compile(expr, '<filter>', 'eval')

    def fn(m):
        return eval(code, {}, {'m': m})
    return fn


class _Echo:
    def __init__(self, args):
        self.args = args
        self.field = None
        if args.field is not None:
            self.field = [f for f in args.field.split('.') if f]
            if not self.field:
                raise RuntimeError(f"Invalid field value '{args.field}'")
        self.truncate_length = None if args.full_length else args.truncate_length
        self.filter_fn = _make_filter(args.filter_expr) if args.filter_expr else None
        self.done = False

    def callback(self, msg, info):
        sub = msg
        if self.field is not None:
            for field in self.field:
                try:
                    sub = getattr(sub, field)
                except AttributeError as ex:
                    raise RuntimeError(f"Invalid field '{'.'.join(self.field)}': {ex}")
        if self.filter_fn is not None and not self.filter_fn(sub):
            return
        if self.args.once:
            self.done = True
        a = self.args
        if not hasattr(sub, '__slots__'):
            if a.include_message_info:
                print('---Got new message, message info:---')
                print(info)
                print('---Message data:---')
            print(sub, end='\n---\n')
            return
        if a.csv:
            text = message_to_csv(sub, truncate_length=self.truncate_length,
                                  no_arr=a.no_arr, no_str=a.no_str)
            if a.include_message_info:
                text = f'{",".join(str(x) for x in info.values())},{text}'
            print(text)
            return
        if a.include_message_info:
            print(yaml.dump(info), end='---\n')
        print(message_to_yaml(sub, truncate_length=self.truncate_length, no_arr=a.no_arr,
                              no_str=a.no_str, flow_style=a.flow_style), end='---\n')


def _message_lost(status):
    print('A message was lost!!!\n\ttotal count change:'
          f'{status.total_count_change}'
          f'\n\ttotal count: {status.total_count}', end='---\n')


def _echo(args):
    echo = _Echo(args)
    with CliNode(args) as cli:
        _expand(cli.node, args.topic_name)  # a clear error for an invalid name
        if args.message_type is None:
            msg_type = get_msg_class(cli, args.topic_name, include_hidden_topics=True)
        else:
            msg_type = _message_type_or_error(args.message_type)
            # Let the publishers be discovered first: the QoS is chosen to match them.
            cli.wait_for(lambda: cli.node.count_publishers(args.topic_name) > 0,
                         cli.grace_left())
        if msg_type is None:
            raise RuntimeError('Could not determine the type for the passed topic')
        qos = choose_qos(cli.node, args)
        _subscribe(cli, msg_type, args.topic_name, echo.callback, qos,
                   lost=not args.no_lost_messages, raw=args.raw)
        deadline = None if args.timeout is None else time.monotonic() + args.timeout
        while cli.ok() and not echo.done:
            if deadline is not None:
                left = deadline - time.monotonic()
                if left <= 0:
                    break
                cli.spin_once(left)
            else:
                cli.spin_once()


def _subscribe(cli, msg_type, topic, callback, qos, lost=True, raw=False):
    from rclpy.event_handler import SubscriptionEventCallbacks, UnsupportedEventTypeError
    events = SubscriptionEventCallbacks(message_lost=_message_lost) if lost else None
    try:
        return cli.node.create_subscription(msg_type, topic, callback, qos,
                                            event_callbacks=events, raw=raw)
    except UnsupportedEventTypeError:
        return cli.node.create_subscription(msg_type, topic, callback, qos,
                                            event_callbacks=None, raw=raw)


# --------------------------------------------------------------------------- hz
class TopicHz:
    """Receive-rate statistics of ros2cli's ``topic hz`` (times in integer nanoseconds)."""

    def __init__(self, clock, window_size, filter_fn=None, use_wtime=False):
        from rclpy.clock import Clock, ClockType
        self._clock = Clock(clock_type=ClockType.SYSTEM_TIME) if use_wtime else clock
        self.window_size = window_size
        self.filter_fn = filter_fn
        self.last_printed_tn = 0
        self.msg_t0 = -1
        self.msg_tn = 0
        self.times = []

    def callback(self, msg):
        if self.filter_fn is not None and not self.filter_fn(msg):
            return
        self.add(self._clock.now().nanoseconds)

    def add(self, now_ns):
        if now_ns == 0:  # ROS time not started / reset
            if self.times:
                print('time has reset, resetting counters')
                self.times = []
            return
        if self.msg_t0 < 0 or self.msg_t0 > now_ns:
            self.msg_t0 = now_ns
            self.msg_tn = now_ns
            self.times = []
        else:
            self.times.append(now_ns - self.msg_tn)
            self.msg_tn = now_ns
        if len(self.times) > self.window_size:
            self.times.pop(0)

    def get_hz(self):
        """(rate [Hz], min, max, std dev [s], window) once a second, else None."""
        if not self.times:
            return None
        if self.last_printed_tn == 0:
            self.last_printed_tn = self.msg_tn
            return None
        if self.msg_tn < self.last_printed_tn + 1e9:
            return None
        n = len(self.times)
        mean = sum(self.times) / n
        rate = 1.0 / mean if mean > 0 else 0
        std_dev = math.sqrt(sum((x - mean) ** 2 for x in self.times) / n)
        self.last_printed_tn = self.msg_tn
        return rate * 1e9, min(self.times) * 1e-9, max(self.times) * 1e-9, std_dev * 1e-9, n

    def print_hz(self):
        ret = self.get_hz()
        if ret is None:
            return
        print('average rate: %.3f\n\tmin: %.3fs max: %.3fs std dev: %.5fs window: %s' % ret)


def _hz(args):
    from rclpy.qos import qos_profile_sensor_data
    filter_fn = _make_filter(args.filter_expr) if args.filter_expr else None
    with CliNode(args) as cli:
        _expand(cli.node, args.topic_name)
        msg_class = get_msg_class(cli, args.topic_name, blocking=True,
                                  include_hidden_topics=True)
        if msg_class is None:
            return None
        rt = TopicHz(cli.node.get_clock(), args.window_size, filter_fn=filter_fn,
                     use_wtime=args.use_wtime)
        cli.node.create_subscription(msg_class, args.topic_name, rt.callback,
                                     qos_profile_sensor_data, raw=filter_fn is None)
        while cli.ok():
            cli.spin_once()
            rt.print_hz()


# --------------------------------------------------------------------------- pub
def _pub_qos(args):
    from rclpy.qos import (QoSDurabilityPolicy, QoSPresetProfiles, QoSProfile,
                           QoSReliabilityPolicy)
    if args.qos_profile:
        profile = QoSPresetProfiles.get_from_short_key(args.qos_profile)
    else:  # ros2cli (Jazzy): the most compatible offer
        profile = QoSProfile(reliability=QoSReliabilityPolicy.RELIABLE,
                             durability=QoSDurabilityPolicy.TRANSIENT_LOCAL, depth=1)
    return common.configure_qos(profile, args)


def _pub(args):
    times = 1 if args.once else args.times
    wait_subs = args.wait_matching_subscriptions
    if wait_subs is None:
        wait_subs = int(times != 0)
    msg_class = _message_type_or_error(args.message_type)
    try:
        values = yaml.safe_load(args.values)
    except yaml.YAMLError:
        return 'The passed value needs to be in YAML string or a dictionary'
    if not isinstance(values, dict):
        return 'The passed value needs to be a dictionary in YAML format'
    if args.max_wait_time_secs is not None and wait_subs == 0:
        return ('--max-wait-time-secs option is only effective with '
                '--wait-matching-subscriptions, --once or --times')
    qos = _pub_qos(args)
    with CliNode(args, node_name=args.node_name) as cli:
        pub = cli.node.create_publisher(msg_class, args.topic_name, qos)
        waited = 0.0
        tick = 0
        while pub.get_subscription_count() < wait_subs:
            if tick == 0:
                print(f'Waiting for at least {wait_subs} matching subscription(s)...')
            if args.max_wait_time_secs is not None and waited >= args.max_wait_time_secs:
                return (f'Timed out waiting for subscribers: Expected {wait_subs} subcribers '
                        f'but only got {pub.get_subscription_count()} subscribers')
            tick = (tick + 1) % 10
            time.sleep(0.1)
            waited += 0.1
        msg = msg_class()
        try:
            stamp_setters = set_message_fields(
                msg, values, expand_header_auto=True, expand_time_now=True)
        except Exception as e:
            return 'Failed to populate field: {0}'.format(e)
        print('publisher: beginning loop')
        count = 0

        def publish_one():
            nonlocal count
            now = cli.node.get_clock().now().to_msg()
            for setter in stamp_setters:
                setter(now)
            count += 1
            if args.print and count % args.print == 0:
                print('publishing #%d: %r\n' % (count, msg))
            pub.publish(msg)

        publish_one()
        if times != 1:
            timer = cli.node.create_timer(1.0 / args.rate, publish_one)
            while cli.ok() and (times == 0 or count < times):
                cli.spin_once()
            cli.node.destroy_timer(timer)
        time.sleep(args.keep_alive)  # let the last message reach the wire


# --------------------------------------------------------------------------- parsers
def add_parser(subparsers, make_group):
    parser, verbs = make_group(subparsers, 'topic', 'Various topic related sub-commands')
    parser.add_argument('--include-hidden-topics', action='store_true',
                        help='Consider hidden topics as well')

    # list
    p = verbs.add_parser('list', help='Output a list of available topics',
                         description='Output a list of available topics')
    common.add_strategy_arguments(p)
    p.add_argument('-t', '--show-types', action='store_true',
                   help='Additionally show the topic type')
    p.add_argument('-c', '--count-topics', '--count', action='store_true',
                   help='Only display the number of topics discovered')
    p.add_argument('--include-hidden-topics', '-a', '--all', action='store_true',
                   default=argparse.SUPPRESS, help='Consider hidden topics as well')
    p.add_argument('-v', '--verbose', action='store_true',
                   help='List full details about each topic')
    p.set_defaults(func=_list)

    # info
    p = verbs.add_parser('info', help='Print information about a topic',
                         description='Print information about a topic')
    common.add_strategy_arguments(p)
    p.add_argument('topic_name', help="Name of the ROS topic to get info (e.g. '/chatter')")
    p.add_argument('--verbose', '-v', action='store_true',
                   help='Prints detailed information like the node name, node namespace, '
                        'topic type, topic type hash, GUID, and QoS Profile of the '
                        'publishers and subscribers to this topic')
    p.set_defaults(func=_info)

    # type
    p = verbs.add_parser('type', help='Print a topic\'s type',
                         description='Print a topic\'s type')
    common.add_strategy_arguments(p)
    p.add_argument('topic_name', help="Name of the ROS topic to get type (e.g. '/chatter')")
    p.set_defaults(func=_type)

    # echo
    p = verbs.add_parser('echo', help='Output messages from a topic',
                         description='Output messages from a topic')
    common.add_strategy_arguments(p)
    p.add_argument('topic_name', help="Name of the ROS topic to listen to (e.g. '/chatter')")
    p.add_argument('message_type', nargs='?',
                   help="Type of the ROS message (e.g. 'std_msgs/msg/String')")
    common.add_qos_arguments(p, 'subscribe', 'sensor_data')
    p.add_argument('--csv', action='store_true',
                   help='Output all recursive fields separated by commas (e.g. for plotting). '
                        'If --include-message-info is also passed, the following fields are '
                        'prepended: source_timestamp, received_timestamp, '
                        'publication_sequence_number, reception_sequence_number.')
    p.add_argument('--field', type=str, default=None,
                   help="Echo a selected field of a message. Use '.' to select sub-fields. "
                        'For example, to echo the position field of a nav_msgs/msg/Odometry '
                        "message: 'ros2 topic echo /odom --field pose.pose.position'")
    p.add_argument('--full-length', '-f', action='store_true',
                   help='Output all elements for arrays, bytes, and string with a length > '
                        "'--truncate-length', by default they are truncated after "
                        "'--truncate-length' elements with '...'")
    p.add_argument('--truncate-length', '-l', type=common.unsigned_int,
                   default=DEFAULT_TRUNCATE_LENGTH,
                   help='The length to truncate arrays, bytes, and string to (default: %d)'
                        % DEFAULT_TRUNCATE_LENGTH)
    p.add_argument('--no-arr', action='store_true', help="Don't print array fields of messages")
    p.add_argument('--no-str', action='store_true',
                   help="Don't print string fields of messages")
    p.add_argument('--flow-style', action='store_true',
                   help='Print collections in the block style (not available with csv format)')
    p.add_argument('--no-lost-messages', action='store_true',
                   help="Don't report when a message is lost")
    p.add_argument('--raw', action='store_true', help='Echo the raw binary representation')
    p.add_argument('--filter', dest='filter_expr',
                   help='Python expression to filter messages that are printed. Expression '
                        'can use Python builtins as well as m (the message).')
    p.add_argument('--once', action='store_true',
                   help='Print the first message received and then exit.')
    p.add_argument('--timeout', metavar='N', type=common.positive_float, default=None,
                   help='Set a timeout in seconds for waiting')
    p.add_argument('--include-message-info', '-i', action='store_true',
                   help='Shows the associated message info.')
    p.set_defaults(func=_echo)

    # hz
    p = verbs.add_parser(
        'hz', help='Print the average receiving rate to screen',
        formatter_class=argparse.RawDescriptionHelpFormatter,
        description='Print the average receiving rate to screen.\n\nnote:\n  This rate '
                    'reflects the receiving rate on subscription, which might be affected by '
                    'platform resources and QoS configuration, and may not exactly match the '
                    "publisher's rate.")
    p.add_argument('topic_name', help="Name of the ROS topic to listen to (e.g. '/chatter')")
    p.add_argument('--window', '-w', dest='window_size', type=common.positive_int,
                   default=DEFAULT_WINDOW_SIZE, metavar='WINDOW',
                   help='window size, in # of messages, for calculating rate (default: %d)'
                        % DEFAULT_WINDOW_SIZE)
    p.add_argument('--filter', dest='filter_expr', default=None, metavar='EXPR',
                   help='only measure messages matching the specified Python expression')
    p.add_argument('--wall-time', dest='use_wtime', default=False, action='store_true',
                   help='calculates rate using wall time which can be helpful when clock is '
                        'not published during simulation')
    common.add_direct_arguments(p)
    p.set_defaults(func=_hz)

    # pub
    p = verbs.add_parser('pub', help='Publish a message to a topic',
                         description='Publish a message to a topic')
    p.add_argument('topic_name', help="Name of the ROS topic to publish to (e.g. '/chatter')")
    p.add_argument('message_type', help="Type of the ROS message (e.g. 'std_msgs/String')")
    p.add_argument('values', nargs='?', default='{}',
                   help="Values to fill the message with in YAML format (e.g. 'data: Hello "
                        "World'), otherwise the message will be published with default "
                        "values. You can use 'now' placeholder to get the current time and "
                        "'auto' placeholder to get a std_msgs.msg.Header with current time "
                        'and empty frame_id.')
    p.add_argument('-r', '--rate', metavar='N', type=common.positive_float, default=1.0,
                   help='Publishing rate in Hz (default: 1)')
    p.add_argument('-p', '--print', metavar='N', type=int, default=1,
                   help='Only print every N-th published message (default: 1)')
    group = p.add_mutually_exclusive_group()
    group.add_argument('-1', '--once', action='store_true',
                       help='Publish one message and exit')
    group.add_argument('-t', '--times', type=common.nonnegative_int, default=0,
                       help='Publish this number of times and then exit')
    p.add_argument('-w', '--wait-matching-subscriptions', type=common.nonnegative_int,
                   default=None,
                   help='Wait until finding the specified number of matching subscriptions. '
                        'Defaults to 1 when using "-1"/"--once"/"--times", otherwise '
                        'defaults to 0.')
    p.add_argument('--max-wait-time-secs', type=common.positive_float, default=None,
                   help='This sets the maximum wait time in seconds if '
                        '--wait-matching-subscriptions is set. By default, this flag is not '
                        'set meaning the subscriber will wait endlessly.')
    p.add_argument('--keep-alive', metavar='N', type=common.positive_float, default=0.1,
                   help='Keep publishing node alive for N seconds after the last msg '
                        '(default: 0.1)')
    p.add_argument('-n', '--node-name', help='Name of the created publishing node')
    common.add_qos_arguments(p, 'publish', None,
                             default_text='reliable, transient_local, depth 1')
    common.add_direct_arguments(p)
    p.set_defaults(func=_pub)
    return parser

