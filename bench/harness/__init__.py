"""The harness layer: controllers, defenses, suites, tasks, rollouts, episode rows, run
folders and backends."""
