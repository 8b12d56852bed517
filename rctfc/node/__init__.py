"""The offboard controller process: MAVLink in, the control law, MAVLink out, flight logs."""
