/* sensor_sim: the SITL's simulated sensors behind the ports of the sensor contract (docs/hardware.md,
 * docs/physics.md): an MPU-6050 register file at I2C address 0x68 behind an mpu6050_i2c_t, and the
 * soles' eight ADC channels behind a soles_adc_t. Portable C (no POSIX, no heap, no float).
 *
 * The data come from outside: in physics mode the last lockstep state frame's IMU data registers and
 * ADC counts (sensor_sim_set_imu_data / sensor_sim_set_counts at each step boundary), in the kinematic
 * SITL the synthetic signals of sensor_sim_synth (the torso level and still; each sole's cells carry the
 * weight share that the CoM's projection over the support feet gives), through the refresh callback
 * the port calls before it answers.
 *
 * The register file (RM-MPU-6000A-00 rev 4.2): 128 registers with their power-on values (0x00, but
 * PWR_MGMT_1 0x40: asleep, and WHO_AM_I 0x68); a write sets the register pointer and writes the bytes
 * after it with auto-increment (read-only registers and their reserved bits are kept); PWR_MGMT_1 bit 7
 * (DEVICE_RESET) puts every register back to its power-on value and self-clears; reads auto-increment
 * from the pointer; the data registers 0x3B..0x48 (ACCEL_XOUT_H .. GYRO_ZOUT_L, big-endian) are a
 * snapshot taken when the read starts (a burst is one sampling instant) and take new data only while
 * the configuration samples (awake, not cycling, a running clock: CLKSEL 0..3): asleep they hold.
 *
 * Bus time (advance callback, simulated microseconds): I2C at 400 kHz, 2.5 us a bit, 9 bits a byte
 * with its acknowledge, plus start, repeated start and stop (a 14-byte burst read with its register
 * address: 156 bits, 390 us); a stuck bus costs SENSOR_SIM_I2C_TIMEOUT_US (the port's timeout); an ADC
 * read SENSOR_SIM_ADC_CONVERSION_US x averaging per channel (assumption: the Teensy core's default
 * conversion speed).
 *
 * Faults (the SITL's control lines): the IMU absent (no acknowledge of the address; the command frame's
 * present bit clear), nack (the address acknowledged, the first data byte not), stuck (SDA held low:
 * every transfer times out), saturate (accelerometer and gyro data read 32767), ok; a sole channel
 * stuck (frozen at its reading when it stuck), open (the cell's lead broken: the pull-down holds the
 * pin at 0), short (the cell shorted: the pin at the supply, full scale), ok.
 */
#ifndef SENSOR_SIM_H
#define SENSOR_SIM_H

#include <stdint.h>

#include "mpu6050.h"
#include "soles.h"

#ifdef __cplusplus
extern "C" {
#endif

#define SENSOR_SIM_I2C_ADDR 0x68u
#define SENSOR_SIM_I2C_BIT_NS 2500u            /* 400 kHz */
#define SENSOR_SIM_I2C_TIMEOUT_US 1000u        /* as lib/sensors_teensy's transfer timeout */
#define SENSOR_SIM_ADC_CONVERSION_US 3u        /* one 12-bit conversion (assumption) */

/* registers (RM-MPU-6000A-00) */
#define MPU_REG_SMPLRT_DIV 0x19u
#define MPU_REG_CONFIG 0x1Au
#define MPU_REG_GYRO_CONFIG 0x1Bu
#define MPU_REG_ACCEL_CONFIG 0x1Cu
#define MPU_REG_ACCEL_XOUT_H 0x3Bu
#define MPU_REG_GYRO_ZOUT_L 0x48u
#define MPU_REG_PWR_MGMT_1 0x6Bu
#define MPU_REG_PWR_MGMT_2 0x6Cu
#define MPU_REG_WHO_AM_I 0x75u

typedef enum {
    SENSOR_SIM_IMU_OK = 0,
    SENSOR_SIM_IMU_ABSENT,
    SENSOR_SIM_IMU_NACK,
    SENSOR_SIM_IMU_STUCK,
    SENSOR_SIM_IMU_SATURATE
} sensor_sim_imu_fault_t;

typedef enum {
    SENSOR_SIM_SOLE_OK = 0,
    SENSOR_SIM_SOLE_STUCK,
    SENSOR_SIM_SOLE_OPEN,
    SENSOR_SIM_SOLE_SHORT
} sensor_sim_sole_fault_t;

typedef struct sensor_sim sensor_sim_t;

/* the synthetic signals' state (sensor_sim_synth) */
typedef struct {
    uint32_t seed;
    uint32_t sample;             /* the IMU sample index of the data held */
    uint8_t has_sample;
    uint32_t adc_reads;          /* noise stream of the ADC */
    int32_t cell_mn[SOLES_CHANNELS];   /* the cells' forces of the last synthesis, mN */
} sensor_sim_synth_t;

struct sensor_sim {
    uint8_t reg[128];            /* the register file */
    uint8_t ptr;                 /* register pointer */
    int16_t data[7];             /* AX, AY, AZ, TEMP, GX, GY, GZ: the source of the data registers */
    uint8_t imu_fault;           /* sensor_sim_imu_fault_t */
    uint16_t counts[SOLES_CHANNELS];   /* the source of the ADC port */
    uint16_t stuck_counts[SOLES_CHANNELS];
    uint8_t sole_fault[SOLES_CHANNELS];  /* sensor_sim_sole_fault_t */
    uint8_t adc_bits, adc_averaging;
    /* counters */
    uint32_t transfers, nacks, timeouts, adc_reads;
    uint32_t bus_us;             /* bus time spent in I2C transfers and ADC reads, total */
    /* callbacks (may be NULL): time passes on the caller's clock; the data are refreshed before a read */
    void *clock_ctx;
    void (*advance)(void *ctx, uint32_t us);
    void *source_ctx;
    void (*refresh)(void *ctx, sensor_sim_t *s);
    mpu6050_i2c_t i2c;
    soles_adc_t adc;
    sensor_sim_synth_t synth;
};

/* Power-on registers, no fault, data 0, ADC bits and averaging as given (12 and 4 on the robot). */
void sensor_sim_init(sensor_sim_t *s, uint8_t adc_bits, uint8_t adc_averaging);
const mpu6050_i2c_t *sensor_sim_i2c(sensor_sim_t *s);
const soles_adc_t *sensor_sim_adc(sensor_sim_t *s);

/* 1 when the configuration samples (PWR_MGMT_1: SLEEP and CYCLE clear, CLKSEL 0..3) and the chip is on the bus */
uint8_t sensor_sim_sampling(const sensor_sim_t *s);
/* the sample period of the configuration: (1 + SMPLRT_DIV) ms with the DLPF on, / 8 with DLPF_CFG 0 or 7, in us */
uint32_t sensor_sim_sample_period_us(const sensor_sim_t *s);

/* new data (ignored while the configuration does not sample: the registers hold) */
void sensor_sim_set_imu_data(sensor_sim_t *s, const int16_t data[7]);
void sensor_sim_set_counts(sensor_sim_t *s, const uint16_t counts[SOLES_CHANNELS]);

/* faults; -1 for an unknown kind or channel */
int sensor_sim_imu_fault(sensor_sim_t *s, sensor_sim_imu_fault_t f);
int sensor_sim_sole_fault(sensor_sim_t *s, uint8_t channel, sensor_sim_sole_fault_t f);

/* what the lockstep command frame carries: PWR_MGMT_1, SMPLRT_DIV, CONFIG, GYRO_CONFIG, ACCEL_CONFIG
 * as written, and whether the chip is on the bus (not absent) */
void sensor_sim_config(const sensor_sim_t *s, uint8_t regs[5], uint8_t *present);

/* The kinematic SITL's synthetic signals at t_us for joint angles q_bam (signed bam32, firmware order:
 * right q1..q5, left q1..q5): the IMU's data at the configured full scale (the torso level and still:
 * +1 g on the torso's z mapped to the chip's axes, no rate, the temperature at 25 C, plus the physics
 * model's noise at the configured DLPF (robot_sensor_constants.h), held per sample period), and the
 * cells' counts (the weight shared by the support feet as the CoM's projection gives, each foot's share
 * among its cells as a rigid plate on four cells, the FSR 402's nominal curve, the ADC's noise). */
void sensor_sim_synth(sensor_sim_t *s, const int32_t q_bam[10], uint32_t t_us);

/* A foot's force (mN) at a CoP in its sole frame (um) shared by its four cells (mN, cell order) as a
 * rigid plate on four equally compliant cells shares it (marcha.physics.soles.distribute): the plane
 * solution while every cell stays loaded, else three cells; the CoP clipped into the cells' rectangle. */
void sensor_sim_distribute(uint8_t foot, int32_t force_mn, int32_t cop_x_um, int32_t cop_y_um,
                           int32_t cell_mn[4]);
/* the nominal noiseless reading (counts at robot.toml's ADC bits) of a cell carrying force_mn */
uint16_t sensor_sim_fsr_counts(int32_t force_mn);

#ifdef __cplusplus
}
#endif

#endif /* SENSOR_SIM_H */
