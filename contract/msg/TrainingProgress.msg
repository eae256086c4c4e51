# One iteration of a cdsp-learn fit (/cdsp/learn/progress in model.mcap). NaN marks an absent number.
string phase                # lm, feasible, step or metric
uint32 iteration            # the phase's own iteration number
float64 objective
float64 data_error          # training velocity RMSE in scaled units (1/s)
float64 constraint_margin   # verified certificate margin, negative = certified; NaN for unconstrained iterates
float64 step_size           # largest change of a network parameter in this step
float64 trust_radius        # NaN where the phase has none
bool accepted
