"""ROS-free trajectory core: reference samples → ring → jitter buffer → segments → guard → twist.

Modules, in data-flow order: reference_sample, sample_ring (cross-process hand-off),
validation, jitter_buffer, clock_skew, quintic, delay_policy, limit_guard (with
limit_profiles), and streamer, the façade the 1 kHz loop calls.
"""
