"""The report program (`python -m benchbench.report`): the paper's tables and figures from records."""
