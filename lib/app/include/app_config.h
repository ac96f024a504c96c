/* Application compile-time configuration: every buffer and rate of lib/app is sized here. */
#ifndef APP_CONFIG_H
#define APP_CONFIG_H

#define APP_TICK_US 10000u          /* servo tick period: 100 Hz, one SYNC_WRITE per tick */
#define APP_JOINTS 10u              /* right q1..q5, left q1..q5 */
#include "gait_params.h"
/* planned instants per step: the firmware_max of samples_per_step in host/marcha/data/params.toml
 * (the one truth; `marcha upload` refuses more before sending, the planner NACKs more) */
#define APP_MAX_INSTANTS GAIT_P_SAMPLES_PER_STEP_FIRMWARE_MAX
#define APP_RX_PER_POLL 128u        /* host bytes handled per app_poll (bounds the time spent on input) */
#define APP_SLICE_GUARD_US 300u     /* a plan slice starts only if its estimated duration plus this fits before the next tick */
#define APP_CPU_MHZ 72u             /* LOG.cycles = slice time (us) x this */
#define APP_LEGACY_LINE_MAX 5u      /* 'ID+64', up to 3 digits, '\n' */
#define APP_FIRMWARE_VERSION 0x000100u  /* 0.1.0 */

#endif /* APP_CONFIG_H */
