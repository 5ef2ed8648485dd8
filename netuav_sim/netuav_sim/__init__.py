"""netuav_sim: scenarios and the in-process closed-loop simulator."""
