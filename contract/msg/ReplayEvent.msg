# Something that happened to a rollout of cdsp-replay (/cdsp/replay/events in rollouts.mcap).
uint8 PERTURBATION=0
uint8 DWELL=1
uint32 rollout              # k of /cdsp/rollouts/<k>/position
string label                # the rollout's label: "start 3" or a task segment's name
uint8 kind                  # PERTURBATION or DWELL
uint32 sample               # the first sample after the event
float64 start_s             # perturbation: when it happened; dwell: when it began (s, the rollout's clock)
float64 end_s               # dwell: when it ended; perturbation: start_s
float64[] delta             # perturbation: the jump of the state; dwell: empty
