//! Rerun blueprints (viewer layouts) for cdsp's recordings.
