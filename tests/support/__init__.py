"""Helpers the tests share: venvs with plugin packages, hand-drawn images and labels, tiny detectors, planted data."""
