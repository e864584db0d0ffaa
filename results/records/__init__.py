"""The reference records of the benchmark (installed as benchbench_reference): the report shows them
for detectors whose weights a machine lacks."""
