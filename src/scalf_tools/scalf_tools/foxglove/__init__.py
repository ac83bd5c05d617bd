"""Live Foxglove view of the running graph: `bridge_core` (served topics, schemas, rate
limits, the foxglove-sdk WebSocket server; no rclpy), `bridge_node` (the `foxglove_bridge`
node: raw subscriptions of the configured topics) and `ws_client` (a small Foxglove
WebSocket client for tests and for checking a running bridge). docs/foxglove.md.
"""
