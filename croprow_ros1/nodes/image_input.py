"""Camera input of the nodes: sensor_msgs/Image or CompressedImage, and a silent-input watchdog.

``ImageInput`` subscribes one camera topic as ``~image_transport``:

* ``raw``: sensor_msgs/Image;
* ``compressed``: sensor_msgs/CompressedImage (JPEG/PNG, decoded in the node with OpenCV:
  Debian 12 has no compressed image_transport plugin);
* ``auto`` (default): CompressedImage when the resolved topic ends in ``/compressed``, else
  whichever type the publisher has (a ``rospy.AnyMsg`` subscription, deserialised by the
  connection's type), so remapping ``image`` onto ``.../image_raw/compressed`` just works.

``InputWatchdog`` warns, naming the resolved topic and what is published instead, when nothing
arrived on a topic for ``timeout`` seconds (wall clock), at start and whenever it goes silent.
"""

from __future__ import annotations

import threading
import time

import rospy
from sensor_msgs.msg import CompressedImage, Image

from croprow_ros1.params import param

TRANSPORTS = ('auto', 'raw', 'compressed')
IMAGE_TYPES = ('sensor_msgs/Image', 'sensor_msgs/CompressedImage')
#: image topics the pipeline publishes itself (never suggested as the camera)
OWN_OUTPUTS = ('crop_row_mask', 'overlay')


def image_transport_param(prefix: str = ''):
    """The ``~image_transport`` node parameter (croprow_ros1.params spec)."""
    return param('auto', f"{prefix}camera message type: 'auto' = CompressedImage when the topic "
                         "ends in /compressed, else whatever the publisher sends (Image or "
                         "CompressedImage); 'raw' = Image; 'compressed' = CompressedImage "
                         "(JPEG/PNG, decoded in the node with OpenCV)", choices=TRANSPORTS)


def input_timeout_param(what: str):
    """The ``~input_timeout`` node parameter (croprow_ros1.params spec)."""
    return param(5.0, f"warn, naming the topic and the topics published instead, when no {what} "
                      "arrived for this long (at start and whenever it goes silent)", 's',
                 lo=0.0, lo_open=True)


def choose_transport(transport: str, resolved_topic: str) -> str:
    """'raw', 'compressed' or 'any' (decide per connection) for ~image_transport and a topic."""
    if transport not in TRANSPORTS:
        raise ValueError(f"~image_transport must be one of {TRANSPORTS}, got {transport!r}")
    if transport == 'auto':
        return 'compressed' if resolved_topic.rstrip('/').endswith('/compressed') else 'any'
    return transport


def silence_message(node: str, what: str, topic: str, age: float | None, waited: float,
                    published: list[tuple[str, str]], types: tuple[str, ...]) -> str:
    """The watchdog's warning text (ROS-free, tested)."""
    if age is None:
        head = f"{node}: no {what} on {topic} since start ({waited:.0f} s)"
    else:
        head = f"{node}: no {what} on {topic} for {age:.1f} s"
    here = [t for t, _ in published if t == topic]
    if here:
        tail = f"; {topic} has a publisher (is it paused, or its type not {' / '.join(types)}?)"
    else:
        # camera candidates: not the pipeline's own image outputs
        others = sorted(t for t, ty in published if ty in types and t != topic
                        and t.rsplit('/', 1)[-1] not in OWN_OUTPUTS)
        tail = f"; nothing publishes {topic}"
        if others:
            tail += f" -- published {' / '.join(types)} topics: {', '.join(others[:6])}"
            tail += ' (remap the launch arg onto one of them)'
    return head + tail


class InputWatchdog:
    """Warns (rospy.logwarn, at most every ``timeout`` s) while ``topic`` is silent.

    ``published_topics`` lists (topic, type) pairs for the warning (default: the master's);
    ``start`` False: no warning thread (``check`` is called by hand)."""

    def __init__(self, node: str, what: str, topic: str, timeout: float,
                 types: tuple[str, ...] = IMAGE_TYPES, published_topics=None,
                 start: bool = True):
        self._published_topics = published_topics or rospy.get_published_topics
        self.node, self.what, self.topic, self.timeout, self.types = node, what, topic, timeout, types
        self.count = 0
        self._start = time.monotonic()
        self._last = None
        self._warned = -1e18
        self._stopped = False
        self._thread = threading.Thread(target=self._run, name=f'{node}_{what}_watchdog',
                                        daemon=True)
        if start:
            self._thread.start()

    def tick(self) -> None:
        self._last = time.monotonic()
        self.count += 1

    def stop(self) -> None:
        self._stopped = True

    def check(self, now: float | None = None) -> str | None:
        """The warning due at ``now`` (and mark it sent), or None."""
        now = time.monotonic() if now is None else now
        ref = self._start if self._last is None else self._last
        if now - ref < self.timeout or now - self._warned < self.timeout:
            return None
        self._warned = now
        try:
            published = [(t, ty) for t, ty in self._published_topics()]
        except Exception:  # master unreachable: say so through the plain message
            published = []
        age = None if self._last is None else now - self._last
        return silence_message(self.node, self.what, self.topic, age, now - self._start,
                               published, self.types)

    def _run(self) -> None:
        while not rospy.is_shutdown() and not self._stopped:
            time.sleep(min(1.0, self.timeout / 2.0))
            if self._stopped:
                break
            msg = self.check()
            if msg:
                rospy.logwarn(msg)


class ImageInput:
    """One camera subscription (Image / CompressedImage / either) feeding ``callback(msg)``."""

    def __init__(self, node: str, topic: str, callback, transport: str = 'auto',
                 queue_size: int = 1, buff_size: int = 2 ** 24, timeout: float = 5.0,
                 what: str = 'image'):
        self._callback = callback
        self.node = node
        self.topic = rospy.resolve_name(topic)
        self.transport = choose_transport(transport, self.topic)
        self._classes = {Image._type: Image, CompressedImage._type: CompressedImage}
        cls = {'raw': Image, 'compressed': CompressedImage, 'any': rospy.AnyMsg}[self.transport]
        self.watchdog = InputWatchdog(node, what, self.topic, timeout)
        # tcp_nodelay: no Nagle delay on the hop (latency), queue_size 1: old frames are dropped
        self.sub = rospy.Subscriber(topic, cls, self._on_msg, queue_size=queue_size,
                                    buff_size=buff_size, tcp_nodelay=True)

    def unregister(self) -> None:
        self.watchdog.stop()
        self.sub.unregister()

    def describe(self) -> str:
        return {'raw': 'sensor_msgs/Image', 'compressed': 'sensor_msgs/CompressedImage',
                'any': 'Image or CompressedImage'}[self.transport]

    def _on_msg(self, msg) -> None:
        if isinstance(msg, rospy.AnyMsg):
            kind = (getattr(msg, '_connection_header', None) or {}).get('type', '')
            cls = self._classes.get(kind)
            if cls is None:
                rospy.logwarn_throttle(
                    5.0, '%s: %s carries %s, not sensor_msgs/Image or CompressedImage; ignored',
                    self.node, self.topic, kind or 'an unknown type')
                return
            try:
                msg = cls().deserialize(msg._buff)
            except Exception as exc:
                rospy.logwarn_throttle(5.0, '%s: undecodable %s on %s (%s)', self.node,
                                             kind, self.topic, exc)
                return
        self.watchdog.tick()
        self._callback(msg)
