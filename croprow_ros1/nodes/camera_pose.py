"""Camera pose from tf (params as the fallback), its static transform, camera_info, and the rviz
row markers.

``CameraPose`` resolves the camera mounting once at start, in a background thread: with
``~camera_pose`` ``auto`` or ``tf`` it looks up ``~base_frame`` -> the camera's optical frame
(``~camera_frame``, or the frame_id of the first camera_info / CropRow) for ``~tf_timeout``
seconds (a Husky's URDF via robot_state_publisher provides it); found, the height, tilt and
forward offset come from it (``croprow_ros1.control.ground.mounting_from_transform``). Otherwise
(or with ``params``) the ``~camera_height/tilt_deg/forward`` parameters are used and, with
``~publish_camera_tf``, broadcast as a static transform so that rviz's fixed frame and the
markers exist. Either way one log line says which was used, and ``~camera_pose_used`` holds it (source,
frames, height, tilt_deg, forward).

``apply_camera_info`` is the one camera_info handler of the nodes that use the intrinsics
(controller, row_state_machine): it hands K and the image size to the node core's setter, logs
the scan-space intrinsics when they change and warns, throttled, on an unusable message (the
previous intrinsics stay).

``RowMarkers`` turns a CropRow into a visualization_msgs/MarkerArray in ``~base_frame``: the
detected row on the ground (green), the exit band (orange) and the filtered end-of-row line
(red), with a text of the heading error and offset.
"""

from __future__ import annotations

import math
import threading
import time

import rospy
from geometry_msgs.msg import Point, TransformStamped
from visualization_msgs.msg import Marker, MarkerArray

from croprow_ros1 import SCAN_SIZE
from croprow_ros1.control import CameraIntrinsics, CameraMounting
from croprow_ros1.control import ground as G
from croprow_ros1.params import param

POSE_SOURCES = ('auto', 'tf', 'params')
DEFAULT_CAMERA_FRAME = 'camera_color_optical_frame'


def pose_params():
    """The node parameter fields (name -> field) that CameraPose / RowMarkers read."""
    return {
        'camera_pose': param('auto', "camera mounting source: 'auto' = tf (base_frame -> camera "
                                     "frame) when it exists within tf_timeout, else the "
                                     "camera_* parameters; 'tf' = the same, warning loudly on "
                                     "the fallback; 'params' = the camera_* parameters",
                             choices=POSE_SOURCES),
        'base_frame': param('base_link', 'robot base frame (tf, markers)', 'frame'),
        'camera_frame': param('', "camera optical frame; '' = the frame_id of the first "
                                  "camera_info or crop_row", 'frame'),
        'tf_timeout': param(3.0, 'how long to wait for the camera transform at start', 's',
                            lo=0.0, hi=60.0),
        'publish_camera_tf': param(True, 'when the pose comes from the parameters: broadcast it '
                                         'as a static transform base_frame -> camera frame'),
        'publish_markers': param(True, 'publish row_markers (visualization_msgs/MarkerArray: '
                                       'row, exit band, end-of-row line on the ground)'),
    }


class CameraPose:
    """The camera mounting in use and where it came from (``source``: 'tf' or 'params')."""

    def __init__(self, params, on_mounting, node: str = 'controller'):
        self.p = params
        self.node = node
        self._on_mounting = on_mounting
        self.mounting = CameraMounting(height=params.camera_height,
                                       tilt=math.radians(params.camera_tilt_deg),
                                       forward=params.camera_forward)
        self.source = 'params'
        self.frame = params.camera_frame or None
        self._frame_seen = threading.Event()
        if self.frame:
            self._frame_seen.set()
        self._static = None
        threading.Thread(target=self._resolve, name='camera_pose', daemon=True).start()

    def saw_frame(self, frame_id: str) -> None:
        if not self._frame_seen.is_set() and frame_id:
            self.frame = frame_id.lstrip('/')
            self._frame_seen.set()

    def _resolve(self) -> None:
        p = self.p
        t0 = time.monotonic()
        self._frame_seen.wait(timeout=max(p.tf_timeout, 5.0))
        frame = self.frame or DEFAULT_CAMERA_FRAME
        self.frame = frame
        why = 'camera_pose: params'
        if p.camera_pose != 'params':
            try:
                import tf2_ros  # lazy: optional; without tf2 the ~camera_* parameters serve

                buf = tf2_ros.Buffer()
                self._listener = tf2_ros.TransformListener(buf)
                left = max(0.1, p.tf_timeout - (time.monotonic() - t0))
                tr = buf.lookup_transform(p.base_frame, frame, rospy.Time(0),
                                          rospy.Duration(left)).transform
                mount, notes = G.mounting_from_transform(
                    (tr.translation.x, tr.translation.y, tr.translation.z),
                    (tr.rotation.x, tr.rotation.y, tr.rotation.z, tr.rotation.w))
            except ImportError as exc:
                why = f'tf2_ros not available ({exc})'
            except Exception as exc:  # no transform in time, or not a usable camera pose
                why = f'no usable tf {p.base_frame} -> {frame} within {p.tf_timeout:g} s ({exc})'
            else:
                self.mounting, self.source = mount, 'tf'
                self._on_mounting(mount)
                self._record(frame)
                rospy.loginfo('%s: camera pose from tf %s -> %s: height %.3f m, tilt %.1f deg, '
                              'forward %.3f m', self.node, p.base_frame, frame, mount.height,
                              math.degrees(mount.tilt), mount.forward)
                for note in notes:
                    rospy.logwarn('%s: camera pose from tf: %s', self.node, note)
                return
        log = rospy.logwarn if p.camera_pose == 'tf' else rospy.loginfo
        m = self.mounting
        log('%s: camera pose from parameters (%s): height %.3f m, tilt %.1f deg, forward %.3f m%s',
            self.node, why, m.height, math.degrees(m.tilt), m.forward,
            f'; broadcasting it as static tf {p.base_frame} -> {frame}'
            if p.publish_camera_tf else '')
        if p.publish_camera_tf:
            self._broadcast(frame)
        self._record(frame)

    def _record(self, frame: str) -> None:
        """``~camera_pose_used``: what the node uses (for rosparam get, tests)."""
        m = self.mounting
        rospy.set_param('~camera_pose_used', {
            'source': self.source, 'base_frame': self.p.base_frame, 'camera_frame': frame,
            'height': float(m.height), 'tilt_deg': float(math.degrees(m.tilt)),
            'forward': float(m.forward)})

    def _broadcast(self, frame: str) -> None:
        try:
            import tf2_ros  # lazy: optional (see _resolve)
        except ImportError as exc:
            rospy.logwarn('%s: cannot broadcast the camera tf: %s', self.node, exc)
            return
        (x, y, z), (qx, qy, qz, qw) = G.mounting_to_transform(self.mounting)
        t = TransformStamped()
        t.header.stamp = rospy.Time.now()
        t.header.frame_id = self.p.base_frame
        t.child_frame_id = frame
        t.transform.translation.x, t.transform.translation.y, t.transform.translation.z = x, y, z
        t.transform.rotation.x, t.transform.rotation.y = qx, qy
        t.transform.rotation.z, t.transform.rotation.w = qz, qw
        self._static = tf2_ros.StaticTransformBroadcaster()
        self._static.sendTransform(t)


def apply_camera_info(node: str, msg, set_camera_info, camera, warn_period: float) -> None:
    """Give a sensor_msgs/CameraInfo to ``set_camera_info(K, width, height)`` (True when the
    intrinsics changed; ValueError when unusable); ``camera()`` returns the scan-space
    CameraIntrinsics now in force, for the log line."""
    try:
        changed = set_camera_info(msg.K, msg.width, msg.height)
    except Exception as exc:  # a malformed message must not kill the subscriber thread
        rospy.logwarn_throttle(warn_period, '%s: unusable camera_info ignored (%s)', node, exc)
        return
    if changed:
        cam = camera()
        rospy.loginfo('%s: camera_info %dx%d -> scan-space fx=%.1f fy=%.1f cx=%.1f cy=%.1f px',
                      node, msg.width, msg.height, cam.fx, cam.fy, cam.cx, cam.cy)


def _points(xy, z: float = 0.02):
    return [Point(x=float(x), y=float(y), z=z) for x, y in xy]


class RowMarkers:
    """CropRow -> MarkerArray on the ground plane of ``base_frame``."""

    NS = 'croprow'

    def __init__(self, base_frame: str, band: tuple[float, float]):
        self.base_frame = base_frame
        self.band = band  # exit band [fraction of H]

    def _marker(self, header, mid: int, kind: int, rgba, width: float = 0.05) -> Marker:
        m = Marker()
        m.header.stamp = header.stamp
        m.header.frame_id = self.base_frame
        m.ns, m.id, m.type, m.action = self.NS, mid, kind, Marker.ADD
        m.pose.orientation.w = 1.0
        m.scale.x = width
        m.color.r, m.color.g, m.color.b, m.color.a = rgba
        m.lifetime = rospy.Duration(1.0)
        return m

    def build(self, msg, mount: CameraMounting, cam: CameraIntrinsics | None) -> MarkerArray:
        cam = cam or CameraIntrinsics()
        out = MarkerArray()
        h = float(msg.height or SCAN_SIZE)
        band = G.band_on_ground(self.band[0] * h, self.band[1] * h, mount, cam,
                                width=float(msg.width or SCAN_SIZE))
        if band:
            m = self._marker(msg.header, 1, Marker.LINE_STRIP, (1.0, 0.6, 0.0, 0.9), 0.03)
            m.points = _points(band + band[:1], 0.01)
            out.markers.append(m)
        row = (G.row_on_ground((msg.anchor_x, msg.anchor_y), (msg.bottom_x, msg.bottom_y),
                               mount, cam) if msg.valid else [])
        m = self._marker(msg.header, 0, Marker.LINE_STRIP, (0.1, 0.9, 0.2, 1.0), 0.06)
        if row:
            m.points = _points(row)
        else:
            m.action = Marker.DELETE
        out.markers.append(m)
        eor = []
        if msg.valid and math.isfinite(msg.eor_filtered):
            a = G.pixel_to_ground(0.0, msg.eor_filtered, mount, cam)
            b = G.pixel_to_ground(float(msg.width or SCAN_SIZE) - 1.0, msg.eor_filtered, mount, cam)
            eor = [a, b] if a and b else []
        m = self._marker(msg.header, 2, Marker.LINE_STRIP, (1.0, 0.1, 0.1, 1.0), 0.05)
        if eor:
            m.points = _points(eor, 0.03)
        else:
            m.action = Marker.DELETE
        out.markers.append(m)
        t = self._marker(msg.header, 3, Marker.TEXT_VIEW_FACING, (1.0, 1.0, 1.0, 1.0))
        t.scale.z = 0.25
        t.pose.position.x = mount.forward + 0.5
        t.pose.position.y = 0.0
        t.pose.position.z = 1.5
        t.text = (f'row {math.degrees(msg.heading_error_rad):+.1f} deg {msg.lateral_offset_px:+.0f} px'
                  f"{'  EOR' if msg.eor_detected else ''}" if msg.valid else 'no row')
        out.markers.append(t)
        return out
