"""Evaluation: Waymo-style detection, MOT and inspection metrics."""
