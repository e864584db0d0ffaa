"""Training networks: one loop (epochs or a time budget, schedule, validation, resume, best checkpoint)
and the detector, RoI and refiner trainers that supply it their data, step and validation."""
