"""ReplaySource: device poses replayed from an MCAP file, looped, timed by the caller's clock.

The file holds ``geometry_msgs/msg/PoseStamped`` (ROS 2 CDR) on topics ``<prefix><serial>``
(default prefix ``/vr/device/``), poses in the VR frame -- what a recording of the OpenVR source
on the VR PC contains. Decoding uses ``mcap-ros2-support``; no rclpy.
"""

from __future__ import annotations

import bisect
from pathlib import Path

from exucobot_vr.devices.device_pose import DevicePose
from exucobot_vr.errors import DeviceUnavailableError
from exucobot_vr.tracking.rigid_transform import RigidTransform

POSE_SCHEMA = "geometry_msgs/msg/PoseStamped"


class ReplaySource:
    def __init__(self, path: Path | str, topic_prefix: str = "/vr/device/") -> None:
        path = Path(path)
        try:
            from mcap.reader import make_reader
            from mcap_ros2.decoder import DecoderFactory
            tracks: dict[str, list[tuple[int, RigidTransform]]] = {}
            with path.open("rb") as stream:
                reader = make_reader(stream, decoder_factories=[DecoderFactory()])
                for schema, channel, message, decoded in reader.iter_decoded_messages():
                    topic = channel.topic
                    if not topic.startswith(topic_prefix) or schema is None \
                            or schema.name != POSE_SCHEMA:
                        continue
                    p, q = decoded.pose.position, decoded.pose.orientation
                    pose = RigidTransform.from_quaternion([p.x, p.y, p.z], [q.x, q.y, q.z, q.w])
                    tracks.setdefault(topic[len(topic_prefix):], []).append(
                        (int(message.log_time), pose))
        except (OSError, ValueError, KeyError, AttributeError) as exc:
            raise DeviceUnavailableError(f"cannot replay device poses from '{path}': "
                                         f"{type(exc).__name__}: {exc}") from exc
        except Exception as exc:  # the mcap reader raises its own error types
            raise DeviceUnavailableError(f"cannot replay device poses from '{path}': "
                                         f"{type(exc).__name__}: {exc}") from exc
        if not tracks:
            raise DeviceUnavailableError(f"'{path}' holds no {POSE_SCHEMA} on '{topic_prefix}*'")
        self._tracks = {s: sorted(t, key=lambda x: x[0]) for s, t in tracks.items()}
        self._t0_ns = min(t[0][0] for t in self._tracks.values())
        self._span_ns = max(1, max(t[-1][0] for t in self._tracks.values()) - self._t0_ns)
        self._start_ns: int | None = None
        self.description = (f"replay of {', '.join(sorted(self._tracks))} from {path} "
                            f"({self._span_ns * 1e-9:.1f} s, looped)")

    def poll(self, now_ns: int) -> dict[str, DevicePose]:
        if self._start_ns is None:
            self._start_ns = now_ns
        t = self._t0_ns + (now_ns - self._start_ns) % (self._span_ns + 1)
        out = {}
        for serial, track in self._tracks.items():
            index = bisect.bisect_right([s for s, _ in track], t) - 1
            if index >= 0:
                out[serial] = DevicePose(serial, "replay", track[index][1], now_ns)
        return out

    def close(self) -> None:
        pass
