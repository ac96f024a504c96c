/* The application's planner port implemented with the project's gait reference (lib/gait) and
 * per-instant GA (lib/gait_optimizer): the planner the firmware and the SITL run.
 *
 * Planning window: the walk's global sample sequence (gait_sample_at: standing start phase, k steps,
 * final standing instant) is cut into windows of samples_per_step samples; window w is the
 * application's "step" w, planned while window w-1 plays. The last window repeats the final
 * standing sample. One slice = one instant (gait sample, gate, GA, pose and ZMP for the log). */
#ifndef APP_PLANNER_MARCHA_H
#define APP_PLANNER_MARCHA_H

#include <stdint.h>

#include "app_ports.h"
#include "gait.h"
#include "gait_optimizer.h"
#include "gait_params.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct {
    gait_params_t gait;
    gait_ga_params_t gau;         /* the user's GA parameters */
    ga_params_t ga;               /* their fixed-point form for ga_run_instant */
    uint32_t total;               /* samples in the walk */
    uint16_t n;                   /* samples per window */
    uint16_t windows;
    uint16_t step, done;          /* window being planned, instants done */
    int32_t warm[GA_GENES];       /* best genes of the last instant planned */
    int32_t warm_prev[GA_GENES];  /* and of the one before (GA_FLAG_PREDICT) */
    uint8_t has_warm;             /* how many of the two are valid */
    ga_workspace_t ws;
} app_marcha_planner_t;

/* Fill port with the functions and ctx = pl (defaults loaded). */
void app_marcha_planner_init(app_marcha_planner_t *pl, app_planner_port_t *port);

#ifdef __cplusplus
}
#endif

#endif /* APP_PLANNER_MARCHA_H */
