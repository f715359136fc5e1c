"""The domain model: surfaces, contacts, stances, states, the robot, geometry and collision."""
