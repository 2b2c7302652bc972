"""``recorder``: chosen topics to CSV, one file per topic (rosbag2 is not available here).

    ros2 run iajr_bringup recorder --ros-args -p output_dir:=runs/hop1
    ros2 run iajr_bringup recorder --ros-args -p output_dir:=runs/bench \\
        -p "topics:=[iajr/encoder, iajr/pwm_cmd, iajr/controller_state]"

Parameters (``recorder.`` is not a prefix here: the node's own parameters):

* ``topics`` (string array): names to record, relative ones resolved in the node's namespace.
  Default: every iajr topic of the README's table and ``/diagnostics``. Types and QoS of these
  are known (``ros_tools.KNOWN_TOPICS``) and they are subscribed at once; any other topic is
  subscribed as soon as the graph shows its type (best effort unless all its publishers are
  reliable).
* ``output_dir`` (string): the folder (created; default ``runs/<local date-time>``).
* ``flush_period`` (double, 1.0 s): how often files are flushed to disk.

Files (``csv_record``): ``<dir>/<topic with / as .>.csv`` -- first column ``time``, the node's
ROS time at reception in seconds (simulated time with ``use_sim_time``), then the message's
fields in ``ros2 topic echo --csv`` order; ``<dir>/manifest.yaml`` lists topic, type, files
and row counts (rewritten atomically every flush and at the end). Memory stays bounded on any
run length (rows go straight to the file); Ctrl-C or SIGTERM closes every file complete
(``ros_interface.run_node`` calls ``safe_stop``), a kill loses at most the last
``flush_period``.
"""

from __future__ import annotations

import datetime as _dt
import os
import sys
from typing import Dict, List

from rclpy.node import Node

from .csv_record import TopicCsv
from .ros_tools import KNOWN_TOPICS, message_class, qos_for

__all__ = ['RecorderNode', 'main', 'DEFAULT_TOPICS']

DEFAULT_TOPICS = list(KNOWN_TOPICS)


def known_topic(full: str):
    """``(type, QoS class)`` of a resolved topic name from the README's table, or None."""
    for key, val in KNOWN_TOPICS.items():
        if key.startswith('/'):
            if full == key:
                return val
        elif full == '/' + key or full.endswith('/' + key):
            return val
    return None


class RecorderNode(Node):
    def __init__(self, node_name: str = 'recorder', **kwargs):
        super().__init__(node_name, **kwargs)
        from rclpy.clock import Clock, ClockType
        from iajr_sim.params import ParameterError
        from iajr_sim.ros_interface import declare_and_get
        from rcl_interfaces.msg import ParameterDescriptor, ParameterType
        self.declare_parameter('topics', DEFAULT_TOPICS, ParameterDescriptor(
            type=ParameterType.PARAMETER_STRING_ARRAY, read_only=True,
            description='topics to record (relative names resolve in the namespace)'))
        topics = list(self.get_parameter('topics').value)
        stamp = _dt.datetime.now().strftime('%Y%m%d-%H%M%S')
        out = declare_and_get(self, 'output_dir', 'string', os.path.join('runs', stamp),
                              'folder for the CSV files', read_only=True)
        flush = declare_and_get(self, 'flush_period', 'double', 1.0,
                                '[s] flush the files this often', read_only=True)
        if not topics or not all(isinstance(t, str) and t.strip() for t in topics):
            raise ParameterError("parameter 'topics': give one or more topic names", 'topics')
        if not flush > 0:
            raise ParameterError(f"parameter 'flush_period': must be > 0, got {flush}",
                                 'flush_period')
        try:
            os.makedirs(out, exist_ok=True)
        except OSError as exc:
            raise ParameterError(f"parameter 'output_dir': cannot create {out!r}: "
                                 f'{exc.strerror}', 'output_dir') from None
        self.output_dir = out
        self.flush_period = float(flush)
        self.writers: Dict[str, TopicCsv] = {}
        self.types: Dict[str, str] = {}
        self._subs = {}
        self._pending: List[str] = []
        self._stopped = False
        for name in topics:
            full = self.resolve_topic_name(name)
            known = known_topic(full)
            if known is not None:
                try:
                    cls = message_class(known[0])
                except (ImportError, AttributeError):
                    self.get_logger().warning(f'{full}: type {known[0]} is not in this '
                                              'workspace: not recorded')
                    continue
                self._subscribe(full, known[0], cls, qos_for(known[1]))
            else:
                self._pending.append(full)
        # wall-clock timers: the files are flushed (and unknown topics looked up) even while
        # simulated time stands still
        wall = Clock(clock_type=ClockType.STEADY_TIME)
        self._flush_timer = self.create_timer(self.flush_period, self._flush, clock=wall)
        self._graph_timer = self.create_timer(0.5, self._lookup, clock=wall) \
            if self._pending else None
        self._write_manifest()
        self.get_logger().info(f'recording {len(topics)} topics to {out}')

    # ---- subscriptions ------------------------------------------------------------------
    def _subscribe(self, topic: str, type_name: str, cls, qos) -> None:
        w = TopicCsv(self.output_dir, topic, flush_period=self.flush_period)
        self.writers[topic] = w
        self.types[topic] = type_name

        def cb(msg, w=w):
            if not self._stopped:
                w.write(self.get_clock().now().nanoseconds * 1e-9, msg)
        self._subs[topic] = self.create_subscription(cls, topic, cb, qos)

    def _lookup(self) -> None:
        if not self._pending:
            return
        graph = dict(self.get_topic_names_and_types())
        for topic in list(self._pending):
            types = graph.get(topic)
            if not types:
                continue
            try:
                cls = message_class(types[0])
            except (ImportError, AttributeError, ValueError):
                self.get_logger().warning(f'{topic}: unknown type {types[0]}: not recorded')
                self._pending.remove(topic)
                continue
            from rclpy.qos import ReliabilityPolicy
            infos = self.get_publishers_info_by_topic(topic)
            reliable = bool(infos) and all(i.qos_profile.reliability ==
                                           ReliabilityPolicy.RELIABLE for i in infos)
            self._subscribe(topic, types[0], cls, qos_for('state' if reliable else 'sensor'))
            self._pending.remove(topic)
            self.get_logger().info(f'recording {topic} ({types[0]})')
        self._write_manifest()

    # ---- files --------------------------------------------------------------------------
    def _flush(self) -> None:
        for w in self.writers.values():
            w.flush()
        self._write_manifest()

    def _write_manifest(self, final: bool = False) -> None:
        import yaml
        from .yaml_params import atomic_write_text
        doc = {'recorder': {'node': self.get_fully_qualified_name(),
                            'use_sim_time': bool(self.get_parameter('use_sim_time').value),
                            'complete': final},
               'topics': {t: {'type': self.types[t],
                              'files': [os.path.basename(f) for f in w.files],
                              'rows': w.rows, 'dropped_layouts': w.dropped}
                          for t, w in self.writers.items()},
               'pending': list(self._pending)}
        try:
            atomic_write_text(os.path.join(self.output_dir, 'manifest.yaml'),
                              yaml.safe_dump(doc, sort_keys=False))
        except OSError as exc:
            self.get_logger().error(f'cannot write the manifest: {exc}')

    def safe_stop(self) -> None:
        """Close every file complete (called by run_node on Ctrl-C / SIGTERM)."""
        if self._stopped:
            return
        self._stopped = True
        for w in self.writers.values():
            w.close()
        self._write_manifest(final=True)
        rows = sum(w.rows for w in self.writers.values())
        self.get_logger().info(f'recorded {rows} messages on {len(self.writers)} topics to '
                               f'{self.output_dir}')


def main(args=None) -> int:
    from iajr_sim.ros_interface import run_node
    return run_node(RecorderNode, 'recorder', args)


if __name__ == '__main__':
    sys.exit(main())
