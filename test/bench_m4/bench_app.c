/* The firmware application's own state (lib/app: link decoder, parameters, the two step buffers
 * of planned instants, ...), which the firmware holds statically. The bench does not run the
 * application (its ports are the Teensy's); the runner reads this size from the Cortex-M4 ELF and
 * adds it to the RAM budget line. */
#include "app.h"

const uint32_t bench_app_state_bytes = (uint32_t)sizeof(app_t);
