/* Teensy 3.1 board configuration of the marcha firmware: pins and buffer sizes (docs/firmware.md). */
#ifndef FW_CONFIG_H
#define FW_CONFIG_H

#define FW_USB_BAUD 115200u          /* USB serial ignores it; kept for monitors */
#define FW_DXL_BAUD 1000000u         /* AX-18A factory baud rate */
#define FW_DXL_HALF_DUPLEX 0         /* 0: Serial1 + direction pin (tri-state buffer / MAX485); 1: single wire on TX1 */
#define FW_DXL_DIR_PIN 2             /* direction pin of the buffer (high = transmit) */
#define FW_LED_PIN 13                /* on while walking, blinking in ESTOP/FAULT */
#define FW_TX_RING 1536u             /* host link bytes queued for USB (LOG records are never blocking): 7 frames of the largest wire size */
#define FW_EEPROM_SIZE 2048u         /* Teensy 3.1 emulated EEPROM */
#define FW_CPU_HZ 72000000u          /* core clock (F_CPU): what the DWT cycle counter of LOG.cycles counts (HELLO_REPLY.cycles_hz) */

/* Hardware e-stop input: a normally-closed e-stop button between this pin and GND. The pin has its
 * pull-up (INPUT_PULLUP): the closed button holds it LOW = run (the run signal is active low);
 * pressing the button, or a cut wire, lets the pull-up take it HIGH = stop. The stop level must
 * hold FW_ESTOP_DEBOUNCE_MS unbroken to latch ESTOP (EVENT ESTOP_INPUT); releasing does not leave
 * ESTOP, CLEAR does (refused while the input still says stop). Without a button the pin must be
 * wired to GND, else the firmware stays in ESTOP. FW_ESTOP_PIN -1: no e-stop input. */
#define FW_ESTOP_PIN 3
#define FW_ESTOP_STOP_LEVEL 1        /* the pin level that means stop: 1 = HIGH (NC button to GND, pull-up) */
#define FW_ESTOP_DEBOUNCE_MS 20u

#endif /* FW_CONFIG_H */
