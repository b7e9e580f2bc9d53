//! The replay source: recorded logs (LCM, CARMEN, RON) fed into the same schedule as
//! the simulator.
