"""Dynamic identification of closed-loop robots from logged encoder and torque data (issue 21):
the closed-loop regressor, base parameters, weighted least squares, excitation trajectories."""
