//! Control: the rotate-translate-rotate waypoint controller (`Control` stage).
