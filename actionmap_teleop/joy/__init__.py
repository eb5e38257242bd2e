"""Everything that produces or interprets joystick input.

- `bag`: read/write rosbag2 bags (Joy helpers plus a generic message reader/writer).
- `script`: scripted Joy sequences (segments of constant stick/button state).
- `linux_js`: the Linux joystick interface (`/dev/input/js*` event records).
- `mapping`: Joy axes -> action vector (dead zone, axis picking, norm clipping).
- `msgs`: building sensor_msgs/Joy messages and the QoS Joy streams use.
"""
