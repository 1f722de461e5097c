"""Drake Systems for the simulated ERIN station (ch. 3): scenarios, station, runners."""
