"""The bundled quadrotor simulator: plant physics (plant.py), disturbances, sensor noise, scenarios,
and the MAVLink autopilot emulation around them (server.py, autopilot.py, cli.py)."""
