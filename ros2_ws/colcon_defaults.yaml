# colcon configuration of the SCalf workspace. Build from this folder: `colcon build`.
build:
  base-paths: ["../src"]
  symlink-install: true
  event-handlers: ["console_direct-", "console_cohesion-", "status-", "summary+"]
test:
  base-paths: ["../src"]
