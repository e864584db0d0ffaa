"""Built-in refiners: what moves the detector's points after it (`refiner=`)."""
