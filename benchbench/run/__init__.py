"""The runner program (`python -m benchbench`): pipeline loop, records, speed, sweep progress, summary."""
