/* The firmware itself on the emulated chip: firmware/marcha_fw.c's fw_init and fw_poll (lib/app's poll
 * loop, its servo tick with the real interpolation and sag feedback, its plan slices as app_plan_slice
 * schedules them) on a bench board: the clock, a host byte queue, a blank EEPROM (the defaults), no
 * LED and no e-stop input, and the simulated AX-18A set of lib/dxl_sim on the bus port. The runner
 * (host/marcha/bench/fw_m4.py) counts each fw_poll and keeps the clock: the simulated bus time plus
 * the CPU time of the poll in progress (bench_fw_cpu_cycles, written by the emulator when the board
 * reads the clock; the flash model's cycles of the firmware's own code, the simulated servos' and the
 * board's left out). What the firmware sends is decoded here (not counted): LOG records, their flags,
 * the late events.
 *
 * The closed-loop walk (bench_fw_boot(1)): the board also wires the sensors' ports, the IMU's I2C and the
 * soles' ADC, to lib/sensor_sim (the SITL's MPU-6050 register file and ADC, its synthetic signals from
 * the joint goals the firmware last sent: the torso level and still, the soles carrying the weight the
 * CoM's projection gives). Their bus time (a 14-byte I2C burst at 400 kHz, 390 us; the ADC's
 * conversions) passes on the simulated clock, as the Teensy's blocking Wire transfer spends it; the
 * register file's and the ADC's own code is the plant's, not counted. */
#include "bench.h"

#include "app_planner_marcha.h"
#include "dxl_sim.h"
#include "host_link.h"
#include "marcha_fw.h"
#include "robot_model.h"
#include "robot_sensor_constants.h"
#include "sensor_sim.h"

static dxl_sim_t bench_fw_sim;
static fw_board_t bench_fw_board;
static uint8_t bench_fw_ee[FW_EEPROM_SIZE];
static uint8_t bench_fw_rx[1024];
static uint16_t bench_fw_rx_head, bench_fw_rx_tail;
static uint8_t bench_fw_seq;
static hl_decoder_t bench_fw_dec;
static hl_frame_t bench_fw_frame;
static sensor_sim_t bench_fw_sensors;
/* the values the queued SET_PARAMS carry, per group (taken from the firmware at a group's first
 * queued command after boot: the commands queued before a poll build on each other) */
static int32_t bench_fw_staged[PS_GROUPS][PS_MAX_VALUES];
static uint8_t bench_fw_staged_from_fw[PS_GROUPS];

/* written by the emulator (host/marcha/bench/fw_m4.py) each time the board reads its clock: the
 * cycles the firmware's own code has run in the fw_poll in progress; 0 natively */
volatile uint32_t bench_fw_cpu_cycles;

/* what the firmware sent: LOG records, the OR of their flags, records by flag, late ticks/plans */
static struct {
    uint32_t logs, flags_or, late_logs, optimized_logs, degraded_logs, tick_late, plan_late, walk_done;
    uint32_t max_log_cycles, nacks, bytes;
} bench_fw_seen;

__attribute__((noinline)) uint32_t bench_fw_cycles(void) { return bench_fw_cpu_cycles; }
__attribute__((noinline)) uint32_t bench_fw_micros(void)
{
    return dxl_sim_now_us(&bench_fw_sim) + bench_fw_cycles() / (FW_CPU_HZ / 1000000u);
}
static int bench_fw_usb_read(void)
{
    if (bench_fw_rx_tail == bench_fw_rx_head) return -1;
    return bench_fw_rx[bench_fw_rx_tail++ % sizeof bench_fw_rx];
}
static int bench_fw_usb_space(void) { return 64; }   /* a full-speed USB packet */
/* the bytes the firmware sent, decoded after the poll by bench_fw_drain (not counted) */
static uint8_t bench_fw_tx[4096];
static uint16_t bench_fw_tx_n;
static void bench_fw_usb_write(const uint8_t *p, uint16_t n)
{
    for (uint16_t i = 0; i < n && bench_fw_tx_n < sizeof bench_fw_tx; i++) bench_fw_tx[bench_fw_tx_n++] = p[i];
}

/* not counted: decode what the firmware sent since the last call */
void bench_fw_drain(uint32_t idx)
{
    (void)idx;
    for (uint16_t i = 0; i < bench_fw_tx_n; i++) {
        bench_fw_seen.bytes++;
        if (hl_decoder_push(&bench_fw_dec, bench_fw_tx[i], &bench_fw_frame) != HL_DEC_FRAME) continue;
        hl_msg_t m;
        hl_field_error_t err;
        if (hl_msg_unpack(bench_fw_frame.type, bench_fw_frame.payload, bench_fw_frame.len, &m, &err) != 0) continue;
        if (bench_fw_frame.type == HL_MSG_LOG) {
            bench_fw_seen.logs++;
            bench_fw_seen.flags_or |= m.log.flags;
            if (m.log.flags & APP_INST_LATE) bench_fw_seen.late_logs++;
            if (m.log.flags & APP_INST_OPTIMIZED) bench_fw_seen.optimized_logs++;
#ifdef APP_INST_DEGRADED
            if (m.log.flags & APP_INST_DEGRADED) bench_fw_seen.degraded_logs++;
#endif
            if (m.log.cycles > bench_fw_seen.max_log_cycles) bench_fw_seen.max_log_cycles = m.log.cycles;
        } else if (bench_fw_frame.type == HL_MSG_EVENT) {
            if (m.event.code == HL_EVENT_TICK_LATE) bench_fw_seen.tick_late++;
            if (m.event.code == HL_EVENT_PLAN_LATE) bench_fw_seen.plan_late++;
            if (m.event.code == HL_EVENT_WALK_DONE) bench_fw_seen.walk_done++;
        } else if (bench_fw_frame.type == HL_MSG_NACK) {
            bench_fw_seen.nacks++;
        }
    }
    bench_fw_tx_n = 0;
}
static uint8_t bench_fw_ee_read(uint16_t addr) { return addr < FW_EEPROM_SIZE ? bench_fw_ee[addr] : 0xFFu; }
static void bench_fw_ee_update(uint16_t addr, uint8_t v)
{
    if (addr < FW_EEPROM_SIZE) bench_fw_ee[addr] = v;
}

/* the sensors' bus time on the simulated clock; their synthetic signals from the firmware's goals */
static void bench_fw_sensor_advance(void *ctx, uint32_t us)
{
    (void)ctx;
    dxl_sim_advance(&bench_fw_sim, us);
}
static void bench_fw_sensor_refresh(void *ctx, sensor_sim_t *s)
{
    (void)ctx;
    sensor_sim_synth(s, fw_app()->goal, dxl_sim_now_us(&bench_fw_sim));
}

/* not counted: the simulated servos, a blank EEPROM, the board (idx 1: with the sensors), then
 * fw_init (counted separately by bench_fw_init) */
void bench_fw_boot(uint32_t idx)
{
    dxl_sim_init(&bench_fw_sim, FW_DXL_BAUD);
    for (uint8_t j = 0; j < MODEL_JOINTS; j++) {
        dxl_sim_add_servo(&bench_fw_sim, MODEL_SERVO_ID_RIGHT[j]);
        dxl_sim_add_servo(&bench_fw_sim, MODEL_SERVO_ID_LEFT[j]);
    }
    for (uint32_t i = 0; i < FW_EEPROM_SIZE; i++) bench_fw_ee[i] = 0xFFu;
    bench_fw_rx_head = bench_fw_rx_tail = 0;
    bench_fw_tx_n = 0;
    bench_fw_seq = 0;
    bench_fw_cpu_cycles = 0;
    for (uint32_t g = 0; g < PS_GROUPS; g++) bench_fw_staged_from_fw[g] = 0;
    hl_decoder_init(&bench_fw_dec);
    uint8_t *s = (uint8_t *)&bench_fw_seen;
    for (uint32_t i = 0; i < sizeof bench_fw_seen; i++) s[i] = 0;
    bench_fw_board.micros = bench_fw_micros;
    bench_fw_board.cycles = bench_fw_cycles;
    bench_fw_board.usb_read = bench_fw_usb_read;
    bench_fw_board.usb_write_space = bench_fw_usb_space;
    bench_fw_board.usb_write = bench_fw_usb_write;
    bench_fw_board.eeprom_read = bench_fw_ee_read;
    bench_fw_board.eeprom_update = bench_fw_ee_update;
    bench_fw_board.led = 0;
    bench_fw_board.dxl = dxl_sim_port(&bench_fw_sim);
    bench_fw_board.estop_pin = 0;
    bench_fw_board.imu = 0;
    bench_fw_board.soles = 0;
    if (idx == 1u) {
        sensor_sim_init(&bench_fw_sensors, (uint8_t)MODEL_ADC_BITS, (uint8_t)MODEL_ADC_AVERAGING);
        bench_fw_sensors.synth.seed = 1u;
        bench_fw_sensors.advance = bench_fw_sensor_advance;
        bench_fw_sensors.refresh = bench_fw_sensor_refresh;
        bench_fw_board.imu = sensor_sim_i2c(&bench_fw_sensors);
        bench_fw_board.soles = sensor_sim_adc(&bench_fw_sensors);
    }
}

/* counted: the firmware's start-up (setup()'s fw_init) */
void bench_fw_init(uint32_t idx)
{
    (void)idx;
    fw_init(&bench_fw_board);
}

static void bench_fw_queue(uint8_t type, const hl_msg_t *m)
{
    uint8_t payload[HL_MAX_PAYLOAD], wire[HL_MAX_WIRE];
    int16_t n = hl_msg_pack(type, m, payload);
    if (n < 0) n = 0;
    size_t w = hl_frame_encode(type, bench_fw_seq++, payload, (uint8_t)n, wire, sizeof wire);
    for (size_t i = 0; i < w; i++) bench_fw_rx[bench_fw_rx_head++ % sizeof bench_fw_rx] = wire[i];
}

/* not counted: queue a host command for the next polls. cmd: 0 HELLO, 1 TORQUE on, 2 PLAN, 3 START,
 * 4 GET_STATUS (the host's keep-alive), 5 / 6 SET_PARAMS of the GA / gait group with field (arg >> 16)
 * set to (int16_t)arg, the other fields as the firmware holds them; 7 the stability gate off in the
 * planner the firmware configured at PLAN (gate_um -1: no instant is kept, the GA searches at every
 * instant, as when replanning from a measured state that is off the reference; [ga] threshold's
 * range has no such value, so it is set in the planner's state, not sent); 8 SET_PARAMS of the app group
 * with field (arg >> 16) set to (int16_t)arg */
void bench_fw_send(uint32_t cmd_arg)
{
    hl_msg_t m;
    uint8_t *z = (uint8_t *)&m;
    for (uint32_t i = 0; i < sizeof m; i++) z[i] = 0;
    const uint32_t cmd = cmd_arg & 0xFFu, arg = cmd_arg >> 8;
    switch (cmd) {
    case 0: m.hello.protocol_version = HL_PROTOCOL_VERSION; bench_fw_queue(HL_MSG_HELLO, &m); break;
    case 1: m.torque.on = 1; bench_fw_queue(HL_MSG_TORQUE, &m); break;
    case 2: bench_fw_queue(HL_MSG_PLAN, &m); break;
    case 3: bench_fw_queue(HL_MSG_START, &m); break;
    case 4: bench_fw_queue(HL_MSG_GET_STATUS, &m); break;
    case 5:
    case 6:
    case 8: {
        const app_t *a = fw_app();
        const uint8_t g = cmd == 5u ? HL_GROUP_GA : cmd == 6u ? HL_GROUP_GAIT : HL_GROUP_APP;
        if (!bench_fw_staged_from_fw[g]) {
            for (uint8_t i = 0; i < a->params.count[g]; i++) bench_fw_staged[g][i] = a->params.values[g][i];
            bench_fw_staged_from_fw[g] = 1;
        }
        m.set_params.group = g;
        m.set_params.count = a->params.count[g];
        const uint8_t field = (uint8_t)(arg >> 16);
        if (field < m.set_params.count) bench_fw_staged[g][field] = (int16_t)(arg & 0xFFFFu);
        for (uint8_t i = 0; i < m.set_params.count; i++) m.set_params.values[i] = bench_fw_staged[g][i];
        bench_fw_queue(HL_MSG_SET_PARAMS, &m);
        break;
    }
    case 7: ((app_marcha_planner_t *)fw_app()->io.planner.ctx)->ga.gate_um = -1; break;
    default: break;
    }
}

/* not counted: queue a WALK (the commanded walk: each step's forward and lateral mm, the pivot in
 * centi-degrees, stop) for the next polls */
void bench_fw_walk(int32_t forward_mm, int32_t lateral_mm, int32_t turn_cdeg, uint32_t stop)
{
    hl_msg_t m;
    uint8_t *z = (uint8_t *)&m;
    for (uint32_t i = 0; i < sizeof m; i++) z[i] = 0;
    m.walk.forward_mm = (int16_t)forward_mm;
    m.walk.lateral_mm = (int16_t)lateral_mm;
    m.walk.turn_cdeg = (int16_t)turn_cdeg;
    m.walk.stop = (uint8_t)stop;
    bench_fw_queue(HL_MSG_WALK, &m);
}

/* not counted: the servos' world moves on by us (bus line time is the simulated bus's own) */
void bench_fw_advance(uint32_t us)
{
    bench_fw_cpu_cycles = 0;
    dxl_sim_advance(&bench_fw_sim, us);
}

/* counted: one fw_poll (the firmware's loop()). out: state, ticks, the step played, the plan's step,
 * instants of it done, plan active, plan ready, us to the next tick (0 if due), the latest tick
 * lateness (us), plans late, steps, instants a step, host bytes the poll read, the sample period (us),
 * the balance layer's correction of the last tick (1: it moved the goals), the state estimate's flags,
 * the IMU's gyro calibrated (the host starts a closed-loop walk once it is), the bus time the poll
 * spent (us on the simulated clock: the servo bus's transfers, the sensors' I2C and ADC) */
void bench_fw_poll(uint32_t idx)
{
    (void)idx;
    const uint16_t tail0 = bench_fw_rx_tail;
    const uint32_t bus0 = dxl_sim_now_us(&bench_fw_sim);
    fw_poll();
    const uint32_t bus_us = dxl_sim_now_us(&bench_fw_sim) - bus0;
    const app_t *a = fw_app();
    const uint32_t now = bench_fw_micros();
    bench_out_n = 0u;
    bench_out[bench_out_n++] = a->state;
    bench_out[bench_out_n++] = (int32_t)a->ticks;
    bench_out[bench_out_n++] = a->step;
    bench_out[bench_out_n++] = a->plan_step;
    bench_out[bench_out_n++] = a->plan_done_inst;
    bench_out[bench_out_n++] = a->plan_active;
    bench_out[bench_out_n++] = a->plan_ready;
    bench_out[bench_out_n++] = (int32_t)(a->next_tick_us - now) > 0 ? (int32_t)(a->next_tick_us - now) : 0;
    bench_out[bench_out_n++] = (int32_t)a->tick_late_max_us;
    bench_out[bench_out_n++] = a->plans_late;
    bench_out[bench_out_n++] = a->steps;
    bench_out[bench_out_n++] = a->n_inst;
    bench_out[bench_out_n++] = (uint16_t)(bench_fw_rx_tail - tail0);   /* host bytes this poll read */
    bench_out[bench_out_n++] = (int32_t)a->inst_us;
    bench_out[bench_out_n++] = a->balance.active;
    bench_out[bench_out_n++] = (int32_t)a->sense.est.flags;
    bench_out[bench_out_n++] = a->sense.imu.calibrated;
    bench_out[bench_out_n++] = (int32_t)bus_us;
}

/* not counted: what the firmware sent so far (bench_fw_seen, in its order), then the walk's
 * played joint goals of the last tick */
void bench_fw_seen_out(uint32_t idx)
{
    (void)idx;
    const uint32_t *v = &bench_fw_seen.logs;
    bench_out_n = 0u;
    for (uint32_t i = 0; i < sizeof bench_fw_seen / sizeof(uint32_t); i++) bench_out[bench_out_n++] = (int32_t)v[i];
    const app_t *a = fw_app();
    for (uint8_t j = 0; j < APP_JOINTS; j++) bench_out[bench_out_n++] = a->goal[j];
}

/* not counted: instant i of the window the firmware planned last (its plan buffer), as bench_plan_slice
 * reports an instant: joints, CoM, ZMP after, fitness (the check that the bench's planner window is
 * the firmware's) */
void bench_fw_instant(uint32_t i)
{
    const app_t *a = fw_app();
    const app_instant_t *in = &a->buf[a->plan_buf][i < APP_MAX_INSTANTS ? i : 0u];
    bench_out_n = 0u;
    for (uint8_t j = 0; j < APP_JOINTS; j++) bench_out[bench_out_n++] = in->q_bam[j];
    bench_out[bench_out_n++] = in->com_um[0];
    bench_out[bench_out_n++] = in->com_um[1];
    bench_out[bench_out_n++] = in->com_um[2];
    bench_out[bench_out_n++] = in->zmp_after_um[0];
    bench_out[bench_out_n++] = in->zmp_after_um[1];
    bench_out[bench_out_n++] = (int32_t)in->fitness;
    bench_out[bench_out_n++] = a->plan_step;
    bench_out[bench_out_n++] = in->flags;
}
