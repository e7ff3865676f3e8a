"""FireTruckAttitude: a 13-DOF water-tower fire truck with spray and active suspension."""
