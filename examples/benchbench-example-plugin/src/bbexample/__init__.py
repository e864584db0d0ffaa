"""An example benchbench plugin package."""
