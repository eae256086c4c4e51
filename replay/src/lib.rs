//! Motion generation from learned contracting models: rollouts, perturbations, goals, tasks and obstacles.
