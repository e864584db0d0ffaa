"""The built-in plugins of benchbench, registered through entry points like any third party's."""
