"""netuav_vehicle."""
