"""Shared-memory primitives between the bridge node and its 1 kHz loop process: a
single-producer single-consumer ring of fixed-size records and a seqlock slot for the latest
state. ROS-free."""
