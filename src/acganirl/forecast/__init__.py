"""Vehicle trajectory forecasting on a grid with a learned reward map (paper Sec. IV.B, Fig. 5)."""
