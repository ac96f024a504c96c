/* Bus-time figures of the Dynamixel schedule on the simulated AX-18A bus (`make bench-dxl`).
 * Prints, for the factory return delay (500 us) and for return delay 0, at 100 Hz with a
 * 3000 us bus budget: bus time per tick (mean, max), the model's figure, reads per tick and the
 * resulting refresh period of each servo's state. Simulated time: no wall-clock in the figures. */
#include <stdint.h>
#include <stdio.h>

#include "dxl_sim.h"
#include "dynamixel.h"

static void run(uint16_t return_delay_units, uint8_t echo)
{
    static dxl_sim_t sim;
    static dxl_bus_t bus;
    static dxl_joint_map_t map;
    static dxl_schedule_t s;
    dxl_config_t cfg;
    dxl_sim_init(&sim, 1000000u);
    for (uint8_t id = 9; id <= 18; id++) {
        dxl_sim_add_servo(&sim, id);
        dxl_sim_set(&sim, id, DXL_AX_RETURN_DELAY, return_delay_units);
    }
    dxl_sim_set_echo(&sim, echo);
    dxl_config_default(&cfg);
    cfg.return_delay_us = (uint16_t)(2u * return_delay_units);
    dxl_bus_init(&bus, dxl_sim_port(&sim), &cfg);
    dxl_joint_map_init(&map);
    dxl_bus_set_joint_map(&bus, &map);
    dxl_schedule_init(&s, &bus, &map, 3000u);
    uint32_t goals[DXL_JOINTS] = { 0 };
    uint64_t sum_bus = 0, sum_model = 0, sum_reads = 0;
    uint32_t max_bus = 0, max_dev_permille = 0;
    const uint32_t ticks = 1000;
    for (uint32_t t = 0; t < ticks; t++) {
        dxl_tick_report_t r;
        dxl_schedule_tick(&s, goals, &r);
        sum_bus += r.bus_us;
        sum_model += r.model_us;
        sum_reads += r.reads;
        if (r.bus_us > max_bus) max_bus = r.bus_us;
        uint32_t dev = r.bus_us > r.model_us ? r.bus_us - r.model_us : r.model_us - r.bus_us;
        uint32_t pm = (uint32_t)((uint64_t)dev * 1000u / r.model_us);
        if (pm > max_dev_permille) max_dev_permille = pm;
        dxl_sim_advance(&sim, 10000u - r.bus_us);
    }
    uint32_t reads_x100 = (uint32_t)(sum_reads * 100u / ticks);
    printf("return delay %3u us, echo %s: bus/tick mean %4u us max %4u us (model mean %4u us, "
           "max deviation %u.%u %%), reads/tick %u.%02u, each servo refreshed every %u.%u ms\n",
           2u * return_delay_units, echo ? "on " : "off", (unsigned)(sum_bus / ticks), (unsigned)max_bus,
           (unsigned)(sum_model / ticks), (unsigned)(max_dev_permille / 10u), (unsigned)(max_dev_permille % 10u),
           (unsigned)(reads_x100 / 100u), (unsigned)(reads_x100 % 100u),
           (unsigned)(10u * DXL_JOINTS * 100u / reads_x100),
           (unsigned)((100u * DXL_JOINTS * 100u / reads_x100) % 10u));
}

int main(void)
{
    dxl_config_t c0;
    dxl_config_default(&c0);
    c0.return_delay_us = 0;
    printf("schedule: 1 SYNC_WRITE (38 bytes, %u us) + READs of 8 bytes (model %u us at return "
           "delay 0) per 10 ms tick, budget 3000 us, 1 Mbps\n",
           (unsigned)dxl_bytes_us(1000000u, 38), (unsigned)dxl_schedule_read_us(&c0));
    run(250, 0);
    run(250, 1);
    run(0, 0);
    run(0, 1);
    return 0;
}
