//! Planning: the obstacle distance grid (`Distances` stage), A* over the grid and path
//! simplification (`Plan` stage).
