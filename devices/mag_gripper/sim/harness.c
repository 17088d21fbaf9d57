/* Mag-Gripper harness: runs the firmware ELF in simavr with a plant model of the gripper.
 *
 *   mag_gripper_sim FIRMWARE.elf
 *
 * The simulated UART0 is joined to a pseudo-terminal, whose name is the first line on stdout
 * ("pty /dev/pts/N"): the driver opens it as it would open the RN42's Bluetooth serial port.
 * Simulated time is paced to the wall clock (the firmware's watchdog and the link speak in ms).
 *
 * The plant, stepped every simulated millisecond:
 *   - PQ12 actuator: stroke x in [0, 1] (20 mm); L293B inputs PD5 (extend) / PD6 (retract) set the
 *     commanded velocity +-V_MAX; the velocity follows it with a first-order lag TAU (both inputs
 *     high brake with TAU_BRAKE); end stops at 0 and 1.
 *   - potentiometer: ADC0 = 5 V * (POT_LO + (POT_HI - POT_LO) x) / 1023.
 *   - FSR on a 10 kOhm divider, R_fsr = 10 kOhm N / F: ADC1 = 5 V * F / (F + 1 N).
 *   - electromagnet on PB0, LED on PB5: read back as pin states.
 *
 * Control channel: one command a line on stdin, one answer a line on stdout.
 *   force N        the contact force on the FSR (N, >= 0)            -> ok
 *   pot COUNTS     force the potentiometer reading (-1: the plant's)  -> ok
 *   drop 0|1       cut (1) or restore (0) the serial link both ways   -> ok
 *   get            -> t=S x=X pot=C in1=0|1 in2=0|1 mag=0|1 led=0|1 force=N drop=0|1 rx=BYTES tx=BYTES
 *   quit           -> ends the harness
 */
#define _GNU_SOURCE
#include <errno.h>
#include <fcntl.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <termios.h>
#include <time.h>
#include <unistd.h>

#include "avr_adc.h"
#include "avr_ioport.h"
#include "avr_uart.h"
#include "sim_avr.h"
#include "sim_elf.h"
#include "sim_irq.h"

#define FREQ 16000000u
#define V_MAX 0.75      /* stroke/s: 15 mm/s of the 20 mm stroke */
#define TAU 0.008       /* s, the motor's lag when driven or coasting */
#define TAU_BRAKE 0.002 /* s, both L293B inputs high */
#define POT_LO 30.0
#define POT_HI 990.0

static avr_t *avr;
static int pty_master = -1;
static int in1, in2, mag, led;
static double x = 0.5, v, force, t_sim;
static int pot_override = -1;
static int dropped;
static int xon = 1;
static unsigned long rx_bytes, tx_bytes;
static unsigned char inq[4096];
static size_t inq_len;
static char ctl[256];
static size_t ctl_len;
static avr_irq_t *uart_in, *adc_pot, *adc_fsr;
static struct timespec t0;
static int quit;
static FILE *out; /* the control channel: the real stdout (simavr's own messages go to stderr) */

static void on_uart_out(avr_irq_t *irq, uint32_t value, void *param)
{
    (void)irq; (void)param;
    if (dropped) return;
    unsigned char c = (unsigned char)value;
    /* non-blocking: with no reader the bytes are lost, as on a UART without flow control */
    if (write(pty_master, &c, 1) == 1) tx_bytes++;
}
static void on_xon(avr_irq_t *irq, uint32_t value, void *param) { (void)irq; (void)value; (void)param; xon = 1; }
static void on_xoff(avr_irq_t *irq, uint32_t value, void *param) { (void)irq; (void)value; (void)param; xon = 0; }
static void on_pin(avr_irq_t *irq, uint32_t value, void *param)
{
    (void)irq;
    *(int *)param = value ? 1 : 0;
}

static double wall(void)
{
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (double)(t.tv_sec - t0.tv_sec) + 1e-9 * (double)(t.tv_nsec - t0.tv_nsec);
}

static void control_line(char *s)
{
    double a;
    int i;
    if (sscanf(s, "force %lf", &a) == 1) {
        if (!isfinite(a) || a < 0 || a > 1000) { fprintf(out, "error force must be in [0, 1000] N\n"); }
        else { force = a; fprintf(out, "ok\n"); }
    } else if (sscanf(s, "pot %d", &i) == 1) {
        if (i < -1 || i > 1023) fprintf(out, "error pot must be in [-1, 1023]\n");
        else { pot_override = i; fprintf(out, "ok\n"); }
    } else if (sscanf(s, "drop %d", &i) == 1) {
        dropped = i ? 1 : 0;
        if (dropped) inq_len = 0;
        fprintf(out, "ok\n");
    } else if (!strncmp(s, "get", 3)) {
        double pot = pot_override >= 0 ? pot_override : POT_LO + (POT_HI - POT_LO) * x;
        fprintf(out, "t=%.3f x=%.4f pot=%.0f in1=%d in2=%d mag=%d led=%d force=%.3f drop=%d rx=%lu tx=%lu\n",
               t_sim, x, pot, in1, in2, mag, led, force, dropped, rx_bytes, tx_bytes);
    } else if (!strncmp(s, "quit", 4)) {
        quit = 1;
        fprintf(out, "ok\n");
    } else {
        fprintf(out, "error unknown command: %s\n", s);
    }
    fflush(out);
}

static void poll_io(void)
{
    unsigned char buf[256];
    ssize_t n = read(pty_master, buf, sizeof buf);
    if (n > 0 && !dropped) {
        size_t room = sizeof inq - inq_len;
        size_t k = (size_t)n < room ? (size_t)n : room;
        memcpy(inq + inq_len, buf, k);
        inq_len += k;
    }
    /* a burst no bigger than the line carries in a millisecond (115200 baud: ~11 bytes) */
    size_t fed = 0;
    while (inq_len && xon && fed < 12) {
        avr_raise_irq(uart_in, inq[0]);
        memmove(inq, inq + 1, --inq_len);
        rx_bytes++;
        fed++;
    }
    char cb[256];
    n = read(STDIN_FILENO, cb, sizeof cb);
    if (n == 0) quit = 1; /* the test went away */
    for (ssize_t i = 0; i < n; i++) {
        if (cb[i] == '\n') { ctl[ctl_len] = 0; control_line(ctl); ctl_len = 0; }
        else if (ctl_len < sizeof ctl - 1) ctl[ctl_len++] = cb[i];
    }
}

static avr_cycle_count_t tick(avr_t *a, avr_cycle_count_t when, void *param)
{
    (void)param;
    const double dt = 0.001;
    t_sim += dt;
    double vcmd = 0, tau = TAU;
    if (in1 && !in2) vcmd = V_MAX;
    else if (in2 && !in1) vcmd = -V_MAX;
    else if (in1 && in2) tau = TAU_BRAKE;
    v += (vcmd - v) * (dt / (tau + dt));
    x += v * dt;
    if (x < 0) { x = 0; v = 0; }
    if (x > 1) { x = 1; v = 0; }
    double pot = pot_override >= 0 ? pot_override : POT_LO + (POT_HI - POT_LO) * x;
    avr_raise_irq(adc_pot, (uint32_t)lround(5000.0 * pot / 1023.0));
    avr_raise_irq(adc_fsr, (uint32_t)lround(5000.0 * force / (force + 1.0)));
    poll_io();
    double ahead = t_sim - wall();
    if (ahead > 0) {
        struct timespec s = {0, (long)(ahead * 1e9)};
        nanosleep(&s, NULL);
    }
    return when + a->frequency / 1000;
}

int main(int argc, char **argv)
{
    /* simavr prints its loader's messages on stdout: keep the real one for the control channel */
    int ctl_fd = dup(STDOUT_FILENO);
    dup2(STDERR_FILENO, STDOUT_FILENO);
    out = fdopen(ctl_fd, "w");
    if (!out) return 2;
    if (argc != 2) { fprintf(stderr, "usage: %s FIRMWARE.elf\n", argv[0]); return 2; }
    elf_firmware_t f;
    memset(&f, 0, sizeof f);
    if (elf_read_firmware(argv[1], &f) != 0) { fprintf(stderr, "cannot read %s\n", argv[1]); return 2; }
    strcpy(f.mmcu, "atmega328p");
    f.frequency = FREQ;
    avr = avr_make_mcu_by_name(f.mmcu);
    if (!avr) { fprintf(stderr, "simavr has no atmega328p\n"); return 2; }
    avr_init(avr);
    avr_load_firmware(avr, &f);
    avr->frequency = FREQ;
    avr->vcc = avr->avcc = avr->aref = 5000;
    avr->log = 1; /* errors only */

    pty_master = posix_openpt(O_RDWR | O_NOCTTY);
    if (pty_master < 0 || grantpt(pty_master) || unlockpt(pty_master)) { perror("pty"); return 2; }
    const char *slave = ptsname(pty_master);
    /* raw before anyone opens it: a cooked pty would echo the firmware's lines back into its UART */
    int sfd = open(slave, O_RDWR | O_NOCTTY);
    struct termios tio;
    if (sfd < 0 || tcgetattr(sfd, &tio)) { perror("pty slave"); return 2; }
    cfmakeraw(&tio);
    tcsetattr(sfd, TCSANOW, &tio); /* sfd stays open: the master never sees a hang-up between clients */
    fcntl(pty_master, F_SETFL, fcntl(pty_master, F_GETFL) | O_NONBLOCK);
    fcntl(STDIN_FILENO, F_SETFL, fcntl(STDIN_FILENO, F_GETFL) | O_NONBLOCK);

    uint32_t flags = 0;
    avr_ioctl(avr, AVR_IOCTL_UART_GET_FLAGS('0'), &flags);
    flags &= ~(AVR_UART_FLAG_STDIO | AVR_UART_FLAG_POLL_SLEEP); /* stdout is the control channel */
    avr_ioctl(avr, AVR_IOCTL_UART_SET_FLAGS('0'), &flags);
    uart_in = avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_INPUT);
    avr_irq_register_notify(avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_OUTPUT), on_uart_out, NULL);
    avr_irq_register_notify(avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_OUT_XON), on_xon, NULL);
    avr_irq_register_notify(avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_OUT_XOFF), on_xoff, NULL);
    avr_irq_register_notify(avr_io_getirq(avr, AVR_IOCTL_IOPORT_GETIRQ('D'), 5), on_pin, &in1);
    avr_irq_register_notify(avr_io_getirq(avr, AVR_IOCTL_IOPORT_GETIRQ('D'), 6), on_pin, &in2);
    avr_irq_register_notify(avr_io_getirq(avr, AVR_IOCTL_IOPORT_GETIRQ('B'), 0), on_pin, &mag);
    avr_irq_register_notify(avr_io_getirq(avr, AVR_IOCTL_IOPORT_GETIRQ('B'), 5), on_pin, &led);
    adc_pot = avr_io_getirq(avr, AVR_IOCTL_ADC_GETIRQ, ADC_IRQ_ADC0);
    adc_fsr = avr_io_getirq(avr, AVR_IOCTL_ADC_GETIRQ, ADC_IRQ_ADC1);
    avr_raise_irq(adc_pot, (uint32_t)lround(5000.0 * (POT_LO + (POT_HI - POT_LO) * x) / 1023.0));
    avr_raise_irq(adc_fsr, 0);

    clock_gettime(CLOCK_MONOTONIC, &t0);
    avr_cycle_timer_register(avr, avr->frequency / 1000, tick, NULL);
    fprintf(out, "pty %s\n", slave);
    fflush(out);
    while (!quit) {
        int st = avr_run(avr);
        if (st == cpu_Done || st == cpu_Crashed) { fprintf(stderr, "firmware stopped (state %d)\n", st); return 1; }
    }
    close(sfd);
    return 0;
}
