/* Links the firmware's portable core (firmware/marcha_fw.c: the application, the planner port
 * and the servo bus adapter, with their static state) into the bench image, so that its static
 * RAM and its worst-case stack are measured on the real objects. It is not run (its board port
 * is the Teensy's); the runner reads its symbols and walks its call graph from fw_poll. */
#include "marcha_fw.h"

typedef struct {
    void (*init)(const fw_board_t *board);
    void (*poll)(void);
} bench_firmware_entry_t;

const bench_firmware_entry_t bench_firmware_entry = { fw_init, fw_poll };
