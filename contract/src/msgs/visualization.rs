//! `visualization_msgs/msg/MarkerArray` (obstacles, goals) — filled in by the replay work.
