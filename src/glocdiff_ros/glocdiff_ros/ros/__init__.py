"""The only rclpy helpers: message conversions, QoS presets, node parameters, diagnostics and
the node runner. core/ never imports this; nodes/, tools/ and tests do."""
