/* marcha application logic (see app.h). */
#include "app.h"

#include "robot_model_constants.h"

/* ------------------------------------------------------------------ helpers */
static int reached(uint32_t now, uint32_t t)
{
    return (int32_t)(now - t) >= 0;
}

static uint32_t now_us(app_t *a)
{
    return a->io.clock.now_us(a->io.clock.ctx);
}

static int32_t app_param(const app_t *a, uint8_t i)
{
    return a->params.values[HL_GROUP_APP][i];
}

uint8_t app_clamp_joints(int32_t q_bam[APP_JOINTS])
{
    uint8_t changed = 0;
    for (uint8_t side = 0; side < 2u; side++) {
        for (uint8_t j = 0; j < MODEL_JOINTS; j++) {
            int32_t lo = (int32_t)MODEL_JOINT_MIN_BAM[j], hi = (int32_t)MODEL_JOINT_MAX_BAM[j];
            if (side == 1u) {   /* left leg: mirrored signs */
                int32_t t = lo;
                lo = -hi;
                hi = -t;
            }
            int32_t *q = &q_bam[side * MODEL_JOINTS + j];
            if (*q < lo) {
                *q = lo;
                changed++;
            } else if (*q > hi) {
                *q = hi;
                changed++;
            }
        }
    }
    return changed;
}

int32_t app_legacy_angle_bam(uint16_t deg)
{
    /* (deg - 90) degrees in bam32: 2^32 / 360 per degree */
    return (int32_t)(((int64_t)deg - 90) * 4294967296LL / 360);
}

int app_validate_app_group(const int32_t *values, uint8_t count, hl_field_error_t *err)
{
    if (count != HL_APP_PARAM_COUNT) {
        err->field = 255u;
        err->value = count;
        err->min = err->max = (int32_t)HL_APP_PARAM_COUNT;
        return 1;
    }
    for (uint8_t i = 0; i < HL_APP_PARAM_COUNT; i++) {
        int32_t v = values[i];
        int ok = v >= hl_app_param_min[i] && v <= hl_app_param_max[i];
        /* link_timeout_ms: 0 (off) or at least two ticks, so a healthy link cannot trip it */
        if (i == HL_APP_LINK_TIMEOUT_MS && v > 0 && v < 20) ok = 0;
        if (!ok) {
            err->field = i;
            err->value = v;
            err->min = i == HL_APP_LINK_TIMEOUT_MS ? 20 : hl_app_param_min[i];
            err->max = hl_app_param_max[i];
            return 1;
        }
    }
    return 0;
}

static int validate_group(app_t *a, uint8_t g, const int32_t *v, uint8_t n, hl_field_error_t *err)
{
    err->field = 255u;
    err->value = err->min = err->max = 0;
    if (g == HL_GROUP_APP) return app_validate_app_group(v, n, err);
    uint8_t want = a->io.planner.group_count(a->io.planner.ctx, g);
    if (n != want) {
        err->value = n;
        err->min = err->max = want;
        return 1;
    }
    return a->io.planner.validate(a->io.planner.ctx, g, v, n, err);
}

static int store_validate(void *ctx, uint8_t g, const int32_t *v, uint8_t n)
{
    hl_field_error_t err;
    return validate_group((app_t *)ctx, g, v, n, &err);
}

/* ------------------------------------------------------------------ sending */
static void send_msg(app_t *a, uint8_t type, uint8_t seq, const hl_msg_t *m)
{
    uint8_t payload[HL_MAX_PAYLOAD];
    uint8_t wire[HL_MAX_WIRE];
    int16_t n = hl_msg_pack(type, m, payload);
    if (n < 0) return;
    size_t w = hl_frame_encode(type, seq, payload, (uint8_t)n, wire, sizeof wire);
    if (w == 0) return;
    a->io.host.write(a->io.host.ctx, wire, (uint16_t)w);
}

static uint8_t next_seq(app_t *a)
{
    return a->tx_seq++;
}

static void send_ack(app_t *a, uint8_t ref_type, uint8_t ref_seq)
{
    hl_msg_t m;
    m.ack.ref_type = ref_type;
    m.ack.ref_seq = ref_seq;
    send_msg(a, HL_MSG_ACK, next_seq(a), &m);
}

static void send_nack(app_t *a, uint8_t ref_type, uint8_t ref_seq, uint8_t reason, const hl_field_error_t *err)
{
    hl_msg_t m;
    m.nack.ref_type = ref_type;
    m.nack.ref_seq = ref_seq;
    m.nack.reason = reason;
    m.nack.field = err ? err->field : 255u;
    m.nack.value = err ? err->value : 0;
    m.nack.min = err ? err->min : 0;
    m.nack.max = err ? err->max : 0;
    send_msg(a, HL_MSG_NACK, next_seq(a), &m);
}

static void send_nack_value(app_t *a, uint8_t ref_type, uint8_t ref_seq, uint8_t reason, int32_t value)
{
    hl_field_error_t e = { 255u, value, 0, 0 };
    send_nack(a, ref_type, ref_seq, reason, &e);
}

static void send_event(app_t *a, uint8_t code, uint8_t detail, int32_t value)
{
    hl_msg_t m;
    m.event.code = code;
    m.event.detail = detail;
    m.event.value = value;
    m.event.time_us = now_us(a);
    send_msg(a, HL_MSG_EVENT, next_seq(a), &m);
}

static void send_status(app_t *a, uint8_t seq)
{
    hl_msg_t m;
    hl_status_t *s = &m.status;
    s->time_us = now_us(a);
    s->state = a->state;
    s->torque = a->torque;
    s->step = a->step;
    s->steps_planned = (uint16_t)(a->plan_ready ? a->plan_step + 1u : a->plan_step);
    s->plans_late = a->plans_late;
    s->ticks = a->ticks;
    s->tick_late_max_us = a->tick_late_max_us;
    s->fault_id = a->fault_id;
    s->fault_code = a->fault_code;
    s->store_status = a->store_status;
    s->rx_errors = a->rx_errors;
    s->log_seq = a->log_index;
    s->log_dropped = a->log_dropped;
    s->legacy_lines = a->legacy_lines;
    s->legacy_rejected = a->legacy_rejected;
    (void)seq;
    send_msg(a, HL_MSG_STATUS, next_seq(a), &m);
}

static void send_log(app_t *a, const app_instant_t *in, uint16_t instant, uint32_t t)
{
    hl_msg_t m;
    hl_log_t *l = &m.log;
    l->index = a->log_index;
    l->time_us = t;
    l->step = a->step;
    l->instant = instant;
    l->flags = in->flags;
    l->zmp_ref_x_um = in->zmp_ref_um[0];
    l->zmp_ref_y_um = in->zmp_ref_um[1];
    l->zmp_before_x_um = in->zmp_before_um[0];
    l->zmp_before_y_um = in->zmp_before_um[1];
    l->zmp_after_x_um = in->zmp_after_um[0];
    l->zmp_after_y_um = in->zmp_after_um[1];
    l->com_x_um = in->com_um[0];
    l->com_y_um = in->com_um[1];
    l->com_z_um = in->com_um[2];
    l->fitness = in->fitness;
    l->generations = in->generations;
    l->cycles = in->cycles;
    l->servo_errors = a->servo_errors;
    if (a->io.host.tx_space(a->io.host.ctx) < HL_MAX_WIRE) {
        a->log_dropped++;   /* never block the tick on a full link */
        return;
    }
    a->servo_errors = 0;
    a->log_index++;
    send_msg(a, HL_MSG_LOG, next_seq(a), &m);
}

/* ------------------------------------------------------------------ planning */
static void plan_start(app_t *a, uint16_t step, uint8_t buf)
{
    a->plan_step = step;
    a->plan_buf = buf;
    a->plan_done_inst = 0;
    a->plan_pending_cycles = 0;
    a->plan_ready = 0;
    a->plan_active = a->io.planner.begin(a->io.planner.ctx, step) == 0;
}

static uint32_t cycles_now(app_t *a)
{
    if (a->io.clock.cycles) return a->io.clock.cycles(a->io.clock.ctx);
    return now_us(a) * APP_CPU_MHZ;
}

/* The slice time estimate is a decaying maximum: a longer slice raises it at once; every shorter
 * slice, and every tick at which planning was due but no slice fitted, takes it part of the way back
 * to the typical slice (the running mean). So one preempted or unusually long slice costs a few
 * ticks of planning, never all of it; slices that are always too long still leave no room (the
 * typical slice itself grows), and the step falls back to the reference pose with PLAN_LATE. */
static void slice_measured(app_t *a, uint32_t dt)
{
    /* the mean starts from 0, so a first slice that was preempted does not become the floor */
    if (dt >= a->slice_typ_us) a->slice_typ_us += (dt - a->slice_typ_us) / 8u;
    else a->slice_typ_us -= (a->slice_typ_us - dt) / 8u;
    if (dt > a->slice_max_us) a->slice_max_us = dt;
    else if (a->slice_max_us > a->slice_typ_us) a->slice_max_us -= (a->slice_max_us - a->slice_typ_us) / 16u;
    if (a->slice_max_us < a->slice_typ_us) a->slice_max_us = a->slice_typ_us;
    a->slice_ran = 1;
}

static void slice_tick_decay(app_t *a)
{
    if (a->plan_active && !a->slice_ran && a->slice_max_us > a->slice_typ_us)
        a->slice_max_us = a->slice_typ_us + (a->slice_max_us - a->slice_typ_us) / 2u;
    a->slice_ran = 0;
}

static void plan_slice(app_t *a)
{
    uint32_t t0 = now_us(a);
    uint32_t c0 = cycles_now(a);
    int done = a->io.planner.slice(a->io.planner.ctx, a->buf[a->plan_buf]);
    uint32_t dc = cycles_now(a) - c0;
    uint32_t dt = now_us(a) - t0;
    slice_measured(a, dt);
    if (done < 0) {
        a->plan_active = 0;
        return;
    }
    uint16_t d = (uint16_t)done;
    if (d > a->n_inst) d = a->n_inst;
    if (d > a->plan_done_inst) {
        uint32_t share = dc / (uint32_t)(d - a->plan_done_inst);
        for (uint16_t i = a->plan_done_inst; i < d; i++) a->buf[a->plan_buf][i].cycles = share;
        a->buf[a->plan_buf][a->plan_done_inst].cycles += a->plan_pending_cycles;   /* its earlier slices */
        a->plan_pending_cycles = 0;
        a->plan_done_inst = d;
    } else if (a->plan_done_inst < a->n_inst) {
        a->plan_pending_cycles += dc;   /* instant still in progress (e.g. the window's smoothing slices) */
    }
    if (a->plan_done_inst >= a->n_inst) {
        a->plan_active = 0;
        a->plan_ready = 1;
        if (a->state == HL_STATE_PLANNING && a->plan_step == 0) a->state = HL_STATE_READY;
    }
}

/* ------------------------------------------------------------------ walking */
static void interpolate(const app_instant_t *p0, const app_instant_t *p1, uint32_t num, uint32_t den, int32_t *q)
{
    for (uint8_t j = 0; j < APP_JOINTS; j++) {
        int64_t d = (int64_t)p1->q_bam[j] - (int64_t)p0->q_bam[j];
        q[j] = (int32_t)((int64_t)p0->q_bam[j] + d * (int64_t)num / (int64_t)den);
    }
}

static void begin_ramp(app_t *a, uint32_t now)
{
    for (uint8_t j = 0; j < APP_JOINTS; j++) a->ramp_from[j] = a->goal[j];
    a->ramp_t0_us = now;
    a->plan_active = 0;
    a->state = HL_STATE_STOPPING;
}

static const app_instant_t *played_instant(app_t *a, uint16_t i)
{
    if (!a->play_ref) return &a->buf[a->play_buf][i];
    /* late step: the reference pose, computed when first needed (instants i and i + 1 cached) */
    uint8_t slot = (uint8_t)(i & 1u);
    if (a->ref_idx[slot] != (int32_t)i) {
        a->io.planner.reference(a->io.planner.ctx, a->step, i, &a->ref_scratch[slot]);
        a->ref_scratch[slot].flags |= APP_INST_LATE;
        a->ref_scratch[slot].cycles = 0;
        a->ref_idx[slot] = (int32_t)i;
    }
    return &a->ref_scratch[slot];
}

static void enter_step(app_t *a, uint16_t step, uint32_t t0)
{
    a->step = step;
    a->step_t0_us = t0;
    a->played_inst = -1;
    if (a->plan_ready && a->plan_step == step) {
        a->play_buf = a->plan_buf;
        a->play_ref = 0;
    } else {
        a->play_ref = 1;   /* the plan is late: reference pose, logged */
        a->ref_idx[0] = a->ref_idx[1] = -1;
        a->plans_late++;
        send_event(a, HL_EVENT_PLAN_LATE, 0, step);
    }
    a->plan_ready = 0;
    a->plan_active = 0;
    if (step + 1u < a->steps) plan_start(a, (uint16_t)(step + 1u), a->play_ref ? 0u : (uint8_t)(a->play_buf ^ 1u));
}

static void walk_tick(app_t *a, uint32_t now)
{
    uint32_t t = now - a->step_t0_us;
    uint32_t step_us = a->inst_us * a->n_inst;
    while (t >= step_us) {
        if (a->step + 1u >= a->steps) {
            a->state = HL_STATE_IDLE;
            send_event(a, HL_EVENT_WALK_DONE, 0, a->steps);
            return;   /* the goals stay on the last pose, the standing pose of the stop extension */
        }
        uint32_t t0 = a->step_t0_us + step_us;
        enter_step(a, (uint16_t)(a->step + 1u), t0);
        t = now - a->step_t0_us;
    }
    uint16_t i = (uint16_t)(t / a->inst_us);
    uint32_t frac = t - (uint32_t)i * a->inst_us;
    /* LOG every instant reached since the last tick */
    while (a->played_inst < (int32_t)i) {
        a->played_inst++;
        uint16_t k = (uint16_t)a->played_inst;
        if (++a->log_skip >= (uint16_t)app_param(a, HL_APP_LOG_EVERY)) {
            a->log_skip = 0;
            send_log(a, played_instant(a, k), k, a->step_t0_us + (uint32_t)k * a->inst_us);
        }
    }
    const app_instant_t *p0 = played_instant(a, i);
    if (i + 1u < a->n_inst) {
        const app_instant_t *p1 = played_instant(a, (uint16_t)(i + 1u));
        interpolate(p0, p1, frac, a->inst_us, a->goal);
    } else {
        for (uint8_t j = 0; j < APP_JOINTS; j++) a->goal[j] = p0->q_bam[j];
    }
}

static void ramp_tick(app_t *a, uint32_t now)
{
    uint32_t ramp_us = (uint32_t)app_param(a, HL_APP_STOP_RAMP_MS) * 1000u;
    uint32_t t = now - a->ramp_t0_us;
    if (t >= ramp_us) {
        for (uint8_t j = 0; j < APP_JOINTS; j++) a->goal[j] = a->stand[j];
        a->state = HL_STATE_IDLE;
        send_event(a, HL_EVENT_STOPPED, 0, a->step);
        return;
    }
    for (uint8_t j = 0; j < APP_JOINTS; j++) {
        int64_t d = (int64_t)a->stand[j] - (int64_t)a->ramp_from[j];
        a->goal[j] = (int32_t)((int64_t)a->ramp_from[j] + d * (int64_t)t / (int64_t)ramp_us);
    }
}

static void servo_tick(app_t *a, uint32_t now)
{
    a->ticks++;
    if (a->estop_pending) {
        a->estop_pending = 0;
        a->io.bus.torque(a->io.bus.ctx, 0);
        a->torque = 0;
        a->write_mask = 0;
    }
    /* link supervision */
    int32_t timeout_ms = app_param(a, HL_APP_LINK_TIMEOUT_MS);
    if (timeout_ms > 0 && (a->state == HL_STATE_PLANNING || a->state == HL_STATE_READY || a->state == HL_STATE_WALKING) &&
        now - a->last_rx_us > (uint32_t)timeout_ms * 1000u) {
        send_event(a, HL_EVENT_LINK_LOST, 0, timeout_ms);
        if (a->state == HL_STATE_WALKING)
            begin_ramp(a, now);
        else {
            a->plan_active = 0;
            a->plan_ready = 0;
            a->state = HL_STATE_IDLE;
        }
    }
    if (a->state == HL_STATE_WALKING) walk_tick(a, now);
    else if (a->state == HL_STATE_STOPPING) ramp_tick(a, now);
    if (a->state == HL_STATE_ESTOP) return;   /* torque off: nothing goes to the bus */
    app_clamp_joints(a->goal);
    app_bus_report_t rep = { 0, 0, 0 };
    int r = a->io.bus.tick(a->io.bus.ctx, a->goal, a->write_mask, &rep);
    a->servo_errors = (uint16_t)(a->servo_errors + rep.errors);
    if (r != 0) {
        a->fault_id = rep.fault_id;
        a->fault_code = rep.fault_code;
        if (a->state == HL_STATE_WALKING || a->state == HL_STATE_STOPPING || a->state == HL_STATE_PLANNING ||
            a->state == HL_STATE_READY) {
            a->state = HL_STATE_FAULT;   /* the walk stops; goals are held where they are */
            a->plan_active = 0;
            a->plan_ready = 0;
            send_event(a, HL_EVENT_SERVO_FAULT, rep.fault_id, rep.fault_code);
        }
    }
}

/* ------------------------------------------------------------------ commands */
static int state_is(const app_t *a, uint8_t s1, uint8_t s2, uint8_t s3)
{
    return a->state == s1 || a->state == s2 || a->state == s3;
}

static void cmd_set_params(app_t *a, const hl_frame_t *f)
{
    const hl_set_params_t *m = &a->msg.set_params;
    if (!(state_is(a, HL_STATE_IDLE, HL_STATE_READY, HL_STATE_FAULT) || a->state == HL_STATE_ESTOP)) {
        send_nack_value(a, f->type, f->seq, HL_NACK_STATE, a->state);
        return;
    }
    hl_field_error_t err;
    if (validate_group(a, m->group, m->values, m->count, &err) != 0) {
        send_nack(a, f->type, f->seq, HL_NACK_PARAM, &err);
        return;
    }
    /* RAM only: SAVE_PARAMS stores (a restart without it brings back the stored set) */
    for (uint8_t i = 0; i < PS_MAX_VALUES; i++) a->params.values[m->group][i] = i < m->count ? m->values[i] : 0;
    a->params.count[m->group] = m->count;
    if (a->state == HL_STATE_READY) a->state = HL_STATE_IDLE;   /* the plan used the old parameters */
    a->plan_ready = 0;
    send_ack(a, f->type, f->seq);
}

static void cmd_save_params(app_t *a, const hl_frame_t *f)
{
    if (!(state_is(a, HL_STATE_IDLE, HL_STATE_READY, HL_STATE_FAULT) || a->state == HL_STATE_ESTOP)) {
        send_nack_value(a, f->type, f->seq, HL_NACK_STATE, a->state);   /* an EEPROM write stalls: not while moving */
        return;
    }
    if (ps_save(&a->io.storage, &a->params) != PS_OK) {
        send_nack(a, f->type, f->seq, HL_NACK_STORE, 0);
        return;
    }
    a->store_status = 0;   /* the store now holds a valid record */
    send_ack(a, f->type, f->seq);
}

static void cmd_plan(app_t *a, const hl_frame_t *f)
{
    if (!state_is(a, HL_STATE_IDLE, HL_STATE_READY, HL_STATE_IDLE)) {
        send_nack_value(a, f->type, f->seq, HL_NACK_STATE, a->state);
        return;
    }
    if (a->io.planner.configure(a->io.planner.ctx, &a->params) != 0) {
        send_nack_value(a, f->type, f->seq, HL_NACK_PARAM, 0);
        return;
    }
    a->steps = a->io.planner.steps(a->io.planner.ctx);
    a->n_inst = a->io.planner.instants(a->io.planner.ctx);
    a->inst_us = a->io.planner.instant_us(a->io.planner.ctx);
    if (a->n_inst == 0 || a->n_inst > APP_MAX_INSTANTS || a->inst_us == 0 || a->steps == 0) {
        send_nack_value(a, f->type, f->seq, HL_NACK_PARAM, a->n_inst);
        return;
    }
    a->state = HL_STATE_PLANNING;
    a->step = 0;
    plan_start(a, 0, 0);
    send_ack(a, f->type, f->seq);
}

static void cmd_start(app_t *a, const hl_frame_t *f)
{
    if (a->state != HL_STATE_READY || !a->plan_ready || a->plan_step != 0) {
        send_nack_value(a, f->type, f->seq, a->state == HL_STATE_IDLE ? HL_NACK_NO_PLAN : HL_NACK_STATE, a->state);
        return;
    }
    if (!a->torque) {   /* READY with a plan, but the servos would not hold it */
        send_nack_value(a, f->type, f->seq, HL_NACK_TORQUE_OFF, a->state);
        return;
    }
    a->log_index = 0;
    a->log_skip = (uint16_t)(app_param(a, HL_APP_LOG_EVERY) - 1);
    a->plans_late = 0;
    a->servo_errors = 0;
    a->state = HL_STATE_WALKING;
    send_ack(a, f->type, f->seq);
    enter_step(a, 0, a->next_tick_us);
}

static void handle_frame(app_t *a, const hl_frame_t *f)
{
    hl_field_error_t err;
    a->last_rx_us = now_us(a);
    if (hl_msg_dir(f->type) != HL_DIR_H2D) {
        send_nack_value(a, f->type, f->seq, HL_NACK_UNKNOWN_TYPE, f->type);
        return;
    }
    uint8_t r = hl_msg_unpack(f->type, f->payload, f->len, &a->msg, &err);
    if (r != 0) {
        send_nack(a, f->type, f->seq, r, &err);
        return;
    }
    if (f->type == HL_MSG_ESTOP) {   /* always obeyed, handshake or not */
        a->state = HL_STATE_ESTOP;
        a->estop_pending = 1;
        a->plan_active = 0;
        a->plan_ready = 0;
        send_ack(a, f->type, f->seq);
        send_event(a, HL_EVENT_ESTOP, 0, 0);
        return;
    }
    if (f->type == HL_MSG_HELLO) {
        if (a->msg.hello.protocol_version != HL_PROTOCOL_VERSION) {
            a->connected = 0;
            send_nack_value(a, f->type, f->seq, HL_NACK_VERSION, (int32_t)HL_PROTOCOL_VERSION);
            return;
        }
        a->connected = 1;
        hl_msg_t m;
        m.hello_reply.protocol_version = HL_PROTOCOL_VERSION;
        m.hello_reply.firmware_version = APP_FIRMWARE_VERSION;
        m.hello_reply.max_payload = HL_MAX_PAYLOAD;
        m.hello_reply.n_gait = a->params.count[HL_GROUP_GAIT];
        m.hello_reply.n_ga = a->params.count[HL_GROUP_GA];
        m.hello_reply.n_app = a->params.count[HL_GROUP_APP];
        m.hello_reply.tick_hz = (uint16_t)(1000000u / APP_TICK_US);
        m.hello_reply.store_status = a->store_status;
        send_msg(a, HL_MSG_HELLO_REPLY, f->seq, &m);
        /* the boot warning may have gone to nobody: repeat it to every host that connects */
        if (a->store_status == 2u) send_event(a, HL_EVENT_STORE_DEFAULTS, 0, a->store_status);
        return;
    }
    if (!a->connected) {
        send_nack_value(a, f->type, f->seq, HL_NACK_NOT_CONNECTED, 0);
        return;
    }
    switch (f->type) {
    case HL_MSG_GET_PARAMS: {
        hl_msg_t m;
        uint8_t g = a->msg.get_params.group;
        m.params.group = g;
        m.params.count = a->params.count[g];
        for (uint8_t i = 0; i < m.params.count; i++) m.params.values[i] = a->params.values[g][i];
        send_msg(a, HL_MSG_PARAMS, f->seq, &m);
        break;
    }
    case HL_MSG_SET_PARAMS: cmd_set_params(a, f); break;
    case HL_MSG_SAVE_PARAMS: cmd_save_params(a, f); break;
    case HL_MSG_PLAN: cmd_plan(a, f); break;
    case HL_MSG_START: cmd_start(a, f); break;
    case HL_MSG_STOP:
        if (a->state == HL_STATE_WALKING)
            begin_ramp(a, now_us(a));   /* the next tick already plays the ramp */
        else if (a->state == HL_STATE_PLANNING || a->state == HL_STATE_READY) {
            a->plan_active = 0;
            a->plan_ready = 0;
            a->state = HL_STATE_IDLE;
        }
        send_ack(a, f->type, f->seq);
        break;
    case HL_MSG_TORQUE:
        if (!(state_is(a, HL_STATE_IDLE, HL_STATE_READY, HL_STATE_FAULT))) {
            send_nack_value(a, f->type, f->seq, HL_NACK_STATE, a->state);
            break;
        }
        a->io.bus.torque(a->io.bus.ctx, a->msg.torque.on);
        a->torque = a->msg.torque.on;
        a->write_mask = a->torque ? APP_ALL_JOINTS : 0u;   /* torque off: no goal is written (it would turn it on) */
        send_ack(a, f->type, f->seq);
        break;
    case HL_MSG_GET_STATUS: send_status(a, f->seq); break;
    case HL_MSG_GET_SERVOS: {   /* every state: what the round-robin status reads last saw */
        hl_msg_t m;
        for (uint8_t j = 0; j < APP_JOINTS; j++) {
            m.servos.id[j] = j < MODEL_JOINTS ? MODEL_SERVO_ID_RIGHT[j] : MODEL_SERVO_ID_LEFT[j - MODEL_JOINTS];
            m.servos.position[j] = 0;
            m.servos.goal[j] = 0xFFFFu;
            m.servos.voltage_dv[j] = m.servos.temperature_c[j] = m.servos.error[j] = 0;
            m.servos.result[j] = 1u;   /* no reading */
        }
        if (a->io.bus.servos) a->io.bus.servos(a->io.bus.ctx, &m.servos);
        send_msg(a, HL_MSG_SERVOS, f->seq, &m);
        break;
    }
    case HL_MSG_CLEAR:
        if (a->state == HL_STATE_ESTOP || a->state == HL_STATE_FAULT) {
            a->state = HL_STATE_IDLE;
            a->fault_id = a->fault_code = 0;
        }
        send_ack(a, f->type, f->seq);
        break;
    case HL_MSG_LEGACY:
        if (a->state != HL_STATE_IDLE) {
            send_nack_value(a, f->type, f->seq, HL_NACK_STATE, a->state);
            break;
        }
        send_ack(a, f->type, f->seq);
        app_enter_legacy(a);
        break;
    default: send_nack_value(a, f->type, f->seq, HL_NACK_UNKNOWN_TYPE, f->type); break;
    }
}

/* ------------------------------------------------------------------ legacy line mode (spec 4) */
static void legacy_line(app_t *a)
{
    /* 'ID + 64', 1..3 digits, value 0..180; IDs of the leg map only */
    uint8_t n = a->legacy_n;
    if (a->legacy_bad || n < 2u || n > 4u) goto reject;
    uint8_t id = (uint8_t)(a->legacy_line[0] - 64u);
    int joint = -1;
    for (uint8_t j = 0; j < MODEL_JOINTS; j++) {
        if (MODEL_SERVO_ID_RIGHT[j] == id) joint = j;
        if (MODEL_SERVO_ID_LEFT[j] == id) joint = (int)(MODEL_JOINTS + j);
    }
    if (joint < 0 || a->legacy_line[0] < 64u) goto reject;
    uint16_t deg = 0;
    for (uint8_t i = 1; i < n; i++) {
        uint8_t c = a->legacy_line[i];
        if (c < '0' || c > '9') goto reject;
        deg = (uint16_t)(deg * 10u + (uint16_t)(c - '0'));
    }
    if (deg > 180u) goto reject;
    a->goal[joint] = app_legacy_angle_bam(deg);   /* clamped to the joint limits before every SYNC_WRITE */
    app_clamp_joints(a->goal);
    a->write_mask = (uint16_t)(a->write_mask | (1u << joint));   /* from now on re-sent every tick */
    a->legacy_lines++;
    return;
reject:
    a->legacy_rejected++;
}

static void legacy_byte(app_t *a, uint8_t b)
{
    a->last_rx_us = now_us(a);
    if (b == 0) {   /* back to framed messages */
        a->state = HL_STATE_IDLE;
        /* the servos that received an angle keep holding it; torque counts as on only when all do */
        a->torque = a->write_mask == APP_ALL_JOINTS;
        hl_decoder_init(&a->dec);
        return;
    }
    if (b == '\n') {
        legacy_line(a);
        a->legacy_n = 0;
        a->legacy_bad = 0;
        return;
    }
    if (a->legacy_n < APP_LEGACY_LINE_MAX)
        a->legacy_line[a->legacy_n++] = b;
    else
        a->legacy_bad = 1;   /* too long: the whole line is rejected at its '\n' */
}

void app_enter_legacy(app_t *a)
{
    a->state = HL_STATE_LEGACY;
    a->legacy_n = 0;
    a->legacy_bad = 0;
    /* no servo is commanded until it receives a legacy angle: its first goal write turns its torque
     * on (AX-18A); each tick re-sends the last received angles only (spec 4) */
    a->write_mask = 0;
    a->torque = 0;
}

/* ------------------------------------------------------------------ init / poll */
void app_init(app_t *a, const app_ports_t *ports)
{
    a->io = *ports;
    hl_decoder_init(&a->dec);
    a->tx_seq = 0;
    a->connected = 0;
    a->rx_errors = 0;
    a->state = HL_STATE_IDLE;
    a->torque = 0;
    a->write_mask = 0;
    a->estop_pending = 0;
    a->ticks = 0;
    a->tick_late_max_us = 0;
    a->fault_id = a->fault_code = 0;
    a->servo_errors = 0;
    a->steps = a->n_inst = 0;
    a->inst_us = 0;
    a->step = 0;
    a->plans_late = 0;
    a->plan_active = a->plan_ready = 0;
    a->plan_step = 0;
    a->plan_pending_cycles = 0;
    a->slice_max_us = 0;
    a->slice_typ_us = 0;
    a->slice_ran = 0;
    a->log_index = 0;
    a->log_dropped = 0;
    a->log_skip = 0;
    a->legacy_n = a->legacy_bad = 0;
    a->legacy_lines = a->legacy_rejected = 0;
    a->ref_idx[0] = a->ref_idx[1] = -1;

    ps_record_t defaults;
    uint8_t expect[PS_GROUPS];
    for (uint8_t g = 0; g < PS_GROUPS; g++)
        for (uint8_t i = 0; i < PS_MAX_VALUES; i++) defaults.values[g][i] = 0;
    for (uint8_t g = 0; g < 2u; g++) {
        defaults.count[g] = a->io.planner.group_count(a->io.planner.ctx, g);
        a->io.planner.defaults(a->io.planner.ctx, g, defaults.values[g]);
    }
    defaults.count[HL_GROUP_APP] = HL_APP_PARAM_COUNT;
    for (uint8_t i = 0; i < HL_APP_PARAM_COUNT; i++) defaults.values[HL_GROUP_APP][i] = hl_app_param_default[i];
    for (uint8_t g = 0; g < PS_GROUPS; g++) expect[g] = defaults.count[g];
    ps_status_t st = ps_load(&a->io.storage, &defaults, expect, store_validate, a, &a->params);
    a->store_status = st == PS_OK ? 0u : st == PS_BLANK ? 1u : 2u;

    a->io.planner.stand(a->io.planner.ctx, a->stand);
    for (uint8_t j = 0; j < APP_JOINTS; j++) a->goal[j] = a->stand[j];
    app_clamp_joints(a->goal);
    a->io.bus.torque(a->io.bus.ctx, 0);
    uint32_t now = now_us(a);
    a->last_rx_us = now;
    a->next_tick_us = now + APP_TICK_US;
    send_event(a, HL_EVENT_BOOT, 0, a->store_status);
    if (a->store_status == 2u) send_event(a, HL_EVENT_STORE_DEFAULTS, 0, a->store_status);
}

uint32_t app_poll(app_t *a)
{
    /* input first: a STOP or ESTOP that arrived is obeyed by the tick below */
    for (uint16_t k = 0; k < APP_RX_PER_POLL; k++) {
        int16_t b = a->io.host.read_byte(a->io.host.ctx);
        if (b < 0) break;
        if (a->state == HL_STATE_LEGACY) {
            legacy_byte(a, (uint8_t)b);
            continue;
        }
        hl_dec_result_t r = hl_decoder_push(&a->dec, (uint8_t)b, &a->frame);
        if (r == HL_DEC_FRAME) {
            handle_frame(a, &a->frame);
        } else if (r == HL_DEC_ERROR) {
            a->rx_errors++;
            send_nack_value(a, a->dec.err_type, a->dec.err_seq, a->dec.error, 0);
        }
    }
    uint32_t now = now_us(a);
    if (reached(now, a->next_tick_us)) {
        uint32_t late = now - a->next_tick_us;
        if (late > a->tick_late_max_us) a->tick_late_max_us = late;
        servo_tick(a, now);
        slice_tick_decay(a);
        a->next_tick_us += APP_TICK_US;
        if (reached(now, a->next_tick_us)) {   /* more than a whole tick late: do not burst, resync */
            send_event(a, HL_EVENT_TICK_LATE, 0, (int32_t)late);
            a->next_tick_us = now + APP_TICK_US;
        }
        now = now_us(a);
    } else if (a->plan_active) {
        uint32_t left = a->next_tick_us - now;
        if (left > a->slice_max_us + APP_SLICE_GUARD_US) {
            plan_slice(a);
            now = now_us(a);
        }
    }
    if (reached(now, a->next_tick_us)) return 0;
    uint32_t left = a->next_tick_us - now;
    if (a->plan_active && left > a->slice_max_us + APP_SLICE_GUARD_US) return 0;   /* another slice fits */
    return left;
}
