/* Mag-Gripper firmware (thesis ch. 3, §3.2): ATmega328P of an Arduino Pro Mini at 16 MHz, 5 V.
 *
 * What it does, every millisecond (Timer0 tick):
 *   - reads the actuator's potentiometer (ADC0) and the FSR (ADC1);
 *   - drives the PQ12 linear actuator through the L293B (PD5 extend, PD6 retract; both high brakes)
 *     towards the target of the current configuration, with a dead band;
 *   - runs the configuration state machine conf(ae, sr, at): IDLE, PRE (pre-grasping: magnet on,
 *     jaws fully open, FSR read), GRASP (FSR over threshold: jaws close, magnet off), REL (release:
 *     magnet off, readings ignored, jaws at half opening) and FAULT (magnet off, actuator stopped);
 *   - keeps the electromagnet (PB0) within its duty limit (a heat budget: +1 per ms on, -1 per ms off;
 *     at the limit the magnet is forced off until the budget is half spent);
 *   - trips the heartbeat watchdog: no valid frame for `hb_ms` puts the gripper in FAULT;
 *   - sends a telemetry line every `tel_ms`.
 * Frames come over the UART (RN42 Bluetooth SPP, 115200 baud); docs/ch3_mag_gripper.md is the protocol.
 * The AVR's own watchdog resets the chip if the main loop ever hangs (the pins then reset to inputs:
 * magnet and motor off).
 */
#include <avr/interrupt.h>
#include <avr/io.h>
#include <avr/sleep.h>
#include <avr/wdt.h>
#include <stdint.h>
#include <string.h>
#include <util/atomic.h>

#include "link.h"

#define FW_VERSION "MG1"
#define BAUD_UBRR 16 /* 115200 baud with U2X at 16 MHz (-0.8 %) */

/* pins */
#define MOTOR_PORT PORTD
#define MOTOR_DDR DDRD
#define MOTOR_EXTEND PD5
#define MOTOR_RETRACT PD6
#define MAGNET_PORT PORTB
#define MAGNET_DDR DDRB
#define MAGNET_PIN PB0
#define LED_PIN PB5
#define ADC_POT 0
#define ADC_FSR 1

/* actuator targets (potentiometer counts); the linkage maps them to jaw openings (plugin: linkage.py) */
#define POT_CLOSED 60u
#define POT_OPEN 960u
#define POT_HALF ((POT_CLOSED + POT_OPEN) / 2u)
#define POT_BROKEN_LO 8u   /* a broken wiper or lead reads a rail */
#define POT_BROKEN_HI 1015u
#define DEADBAND_START 16
#define DEADBAND_STOP 6
#define DRIVE_TIMEOUT_MS 3000u /* a full stroke takes ~1.4 s: beyond this the actuator is stalled */

/* limits of what CFG may set: a host may tighten the duty limit, never loosen it */
#define DUTY_MAX_MS 15000u
#define DUTY_MIN_MS 100u
#define HB_DEFAULT_MS 500u
#define HB_MIN_MS 50u
#define HB_MAX_MS 2000u
#define TEL_DEFAULT_MS 50u
#define CONTACT_SAMPLES 3u /* consecutive ms over threshold: one noisy sample is not a contact */

enum state { ST_IDLE, ST_PRE, ST_GRASP, ST_REL, ST_FAULT };
static const char *const STATE_NAME[] = {"IDLE", "PRE", "GRASP", "REL", "FAULT"};

#define FLAG_DUTY 1u   /* cooling: the duty limit holds the magnet off */
#define FLAG_STALL 2u  /* the actuator did not reach its target in time */
#define FLAG_ARMED 4u  /* the heartbeat watchdog is armed */

static volatile uint32_t g_ms;

/* -- UART: interrupt-driven rings ------------------------------------------------------------ */
#define RX_SIZE 128u
#define TX_SIZE 256u
static volatile uint8_t rx_buf[RX_SIZE];
static volatile uint8_t rx_head, rx_tail;
static volatile uint8_t tx_buf[TX_SIZE];
static volatile uint8_t tx_head, tx_tail; /* uint8 indices wrap at 256 == TX_SIZE */

ISR(USART_RX_vect)
{
    uint8_t c = UDR0;
    uint8_t next = (uint8_t)((rx_head + 1u) % RX_SIZE);
    if (next != rx_tail) { rx_buf[rx_head] = c; rx_head = next; } /* full: the byte is lost, the line fails its CRC */
}

ISR(USART_UDRE_vect)
{
    if (tx_head == tx_tail) { UCSR0B &= (uint8_t)~(1 << UDRIE0); return; }
    UDR0 = tx_buf[tx_tail];
    tx_tail = (uint8_t)(tx_tail + 1u);
}

ISR(TIMER0_COMPA_vect) { g_ms++; }

static uint32_t now_ms(void)
{
    uint32_t t;
    ATOMIC_BLOCK(ATOMIC_RESTORESTATE) { t = g_ms; }
    return t;
}

static void tx_byte(uint8_t c)
{
    uint8_t next = (uint8_t)(tx_head + 1u);
    while (next == tx_tail) wdt_reset(); /* wait for room: at most one line's time */
    tx_buf[tx_head] = c;
    tx_head = next;
    UCSR0B |= (1 << UDRIE0);
}

/* -- line output ------------------------------------------------------------------------------ */
static char out_body[LINK_MAX_LINE];
static uint8_t out_len;

static void out_begin(void) { out_len = 0; }
static void out_str(const char *s)
{
    while (*s && out_len < LINK_MAX_LINE - 4) out_body[out_len++] = *s++;
}
static void out_u32(uint32_t v)
{
    char tmp[11];
    uint8_t n = 0;
    do { tmp[n++] = (char)('0' + v % 10u); v /= 10u; } while (v);
    while (n && out_len < LINK_MAX_LINE - 4) out_body[out_len++] = tmp[--n];
}
static void out_i8(int8_t v)
{
    if (v < 0) { out_str("-"); out_u32((uint32_t)(-v)); } else out_u32((uint32_t)v);
}
static void out_sep(void) { out_str(","); }
static void out_end(void)
{
    static const char HEX[] = "0123456789ABCDEF";
    uint8_t ck = link_crc8(out_body, out_len);
    tx_byte('$');
    for (uint8_t i = 0; i < out_len; i++) tx_byte((uint8_t)out_body[i]);
    tx_byte('*');
    tx_byte((uint8_t)HEX[ck >> 4]);
    tx_byte((uint8_t)HEX[ck & 15u]);
    tx_byte('\n');
}

/* -- the gripper ------------------------------------------------------------------------------ */
static uint8_t state = ST_IDLE;
static uint16_t pos, fsr, target = POT_HALF;
static int8_t motor;            /* -1 retract, 0 stop, +1 extend */
static uint8_t magnet_request;  /* what the configuration asks (ae); the duty limit may veto it */
static uint8_t magnet_on;
static uint16_t heat;           /* ms of magnet on-time not yet cooled off */
static uint16_t duty_ms = DUTY_MAX_MS;
static uint16_t hb_ms = HB_DEFAULT_MS;
static uint16_t tel_ms = TEL_DEFAULT_MS;
static uint16_t threshold = 300; /* FSR counts (~0.4 N with the harness's FSR divider) */
static uint8_t flags;
static uint8_t contact_count;
static uint32_t pre_since, pre_timeout, drive_since, last_rx, last_tel;
static uint8_t seq_valid;
static uint16_t last_seq;
static uint8_t pot_bad_ms;

static uint16_t adc_read(uint8_t ch)
{
    ADMUX = (uint8_t)((1 << REFS0) | (ch & 7u)); /* AVCC reference */
    ADCSRA |= (1 << ADSC);
    while (ADCSRA & (1 << ADSC)) {}
    return ADC;
}

static void drive(int8_t dir)
{
    if (dir > 0) { MOTOR_PORT = (uint8_t)((MOTOR_PORT | (1 << MOTOR_EXTEND)) & ~(1 << MOTOR_RETRACT)); }
    else if (dir < 0) { MOTOR_PORT = (uint8_t)((MOTOR_PORT | (1 << MOTOR_RETRACT)) & ~(1 << MOTOR_EXTEND)); }
    else { MOTOR_PORT &= (uint8_t)~((1 << MOTOR_EXTEND) | (1 << MOTOR_RETRACT)); }
    motor = dir;
}

static void set_magnet(uint8_t on)
{
    if (on) MAGNET_PORT |= (1 << MAGNET_PIN); else MAGNET_PORT &= (uint8_t)~(1 << MAGNET_PIN);
    magnet_on = on;
}

static void event(const char *name, uint32_t arg)
{
    out_begin();
    out_str("E,"); out_u32(now_ms()); out_sep(); out_str(name); out_sep(); out_u32(arg);
    out_end();
}

static void status_fields(void)
{
    out_str(STATE_NAME[state]); out_sep();
    out_u32(pos); out_sep(); out_u32(target); out_sep(); out_u32(fsr); out_sep();
    out_u32(magnet_on); out_sep(); out_i8(motor); out_sep(); out_u32(heat); out_sep(); out_u32(flags);
}

static void enter(uint8_t s)
{
    state = s;
    contact_count = 0;
    switch (s) {
    case ST_IDLE: magnet_request = 0; target = pos; break;                 /* hold where it is */
    case ST_PRE: target = POT_OPEN; pre_since = now_ms(); break;         /* magnet_request set by PRE */
    case ST_GRASP: magnet_request = 0; target = POT_CLOSED; break;
    case ST_REL: magnet_request = 0; target = POT_HALF; break;
    default: magnet_request = 0; break;
    }
    flags &= (uint8_t)~FLAG_STALL;
    drive_since = now_ms();
}

static void fault(const char *why, uint32_t arg)
{
    set_magnet(0);
    drive(0);
    magnet_request = 0;
    if (state != ST_FAULT) { state = ST_FAULT; event(why, arg); }
    PORTB |= (1 << LED_PIN);
}

/* one millisecond of control */
static void control(uint32_t t)
{
    pos = adc_read(ADC_POT);
    fsr = adc_read(ADC_FSR);

    if (pos < POT_BROKEN_LO || pos > POT_BROKEN_HI) {
        if (pot_bad_ms < 255u) pot_bad_ms++; /* saturates: a count that wrapped would hide a lasting fault */
        if (pot_bad_ms >= 20u && state != ST_FAULT) fault("POT", pos);
    } else pot_bad_ms = 0;

    if ((flags & FLAG_ARMED) && state != ST_FAULT && (uint32_t)(t - last_rx) >= hb_ms)
        fault("WDOG", t - last_rx);

    if (state == ST_PRE) {
        if (fsr >= threshold) {
            if (++contact_count >= CONTACT_SAMPLES) { event("CONTACT", fsr); enter(ST_GRASP); }
        } else contact_count = 0;
        if (state == ST_PRE && pre_timeout && (uint32_t)(t - pre_since) >= pre_timeout) {
            event("TIMEOUT", t - pre_since);
            enter(ST_IDLE);
        }
    }

    /* duty limit: the heat budget */
    if (magnet_on) { if (heat < 0xFFFFu) heat++; } else if (heat) heat--;
    if (heat >= duty_ms && !(flags & FLAG_DUTY)) { flags |= FLAG_DUTY; event("DUTY", heat); }
    if ((flags & FLAG_DUTY) && heat <= duty_ms / 2u) flags &= (uint8_t)~FLAG_DUTY;
    set_magnet(state != ST_FAULT && magnet_request && !(flags & FLAG_DUTY));

    /* actuator position servo (bang-bang with a dead band; the L293B has no speed input here) */
    if (state == ST_FAULT) { drive(0); return; }
    int16_t err = (int16_t)target - (int16_t)pos;
    int8_t dir = motor;
    if (motor == 0) { if (err > DEADBAND_START) dir = 1; else if (err < -DEADBAND_START) dir = -1; }
    else if ((motor > 0 && err <= DEADBAND_STOP) || (motor < 0 && err >= -DEADBAND_STOP)) dir = 0;
    if (dir != 0 && motor == 0) drive_since = t;
    if (dir != 0 && (uint32_t)(t - drive_since) > DRIVE_TIMEOUT_MS) {
        dir = 0;
        flags |= FLAG_STALL; /* jaws pressed on thick fabric stall the PQ12: hold, do not burn it */
        target = pos;
        event("STALL", pos);
    }
    drive(dir);
}

/* -- commands ---------------------------------------------------------------------------------- */
static void ack_begin(uint16_t seq, const char *cmd)
{
    out_begin(); out_u32(seq); out_str(",ACK,"); out_str(cmd);
}

static void nak(uint16_t seq, const char *why)
{
    out_begin(); out_u32(seq); out_str(",NAK,"); out_str(why);
    if (!strcmp(why, "SEQ")) { out_sep(); out_u32(last_seq); }
    out_end();
}

static uint8_t arg_u16(const struct link_frame *f, uint8_t i, uint16_t lo, uint16_t hi, uint16_t *v)
{
    return i < f->nfields && !link_u16(f->field[i], v) && *v >= lo && *v <= hi;
}

static void command(struct link_frame *f)
{
    const char *c = f->field[0];
    uint16_t a = 0, b = 0;
    uint16_t seq = f->seq;
    uint8_t n = f->nfields;
    if (seq_valid) {
        uint16_t d = (uint16_t)(seq - last_seq);
        if (d == 0 || d > 32767u) { nak(seq, "SEQ"); return; } /* a replayed or stale frame */
    }
    seq_valid = 1;
    last_seq = seq;
    last_rx = now_ms();
    if (strcmp(c, "BYE")) flags |= FLAG_ARMED;

    if (!strcmp(c, "PING") && n == 1) { ack_begin(seq, c); out_sep(); out_str(FW_VERSION); out_end(); return; }
    if (!strcmp(c, "HB") && n == 1) { ack_begin(seq, c); out_end(); return; }
    if (!strcmp(c, "STAT") && n == 1) {
        ack_begin(seq, c); out_sep(); status_fields(); out_sep(); out_u32(threshold); out_end(); return;
    }
    if (!strcmp(c, "CLR") && n == 1) {
        if (state == ST_FAULT) { PORTB &= (uint8_t)~(1 << LED_PIN); enter(ST_IDLE); }
        ack_begin(seq, c); out_end(); return;
    }
    if (!strcmp(c, "BYE") && n == 1) {
        if (state != ST_FAULT) enter(ST_IDLE);
        set_magnet(0); drive(0);
        flags &= (uint8_t)~FLAG_ARMED;
        ack_begin(seq, c); out_end(); return;
    }
    if (state == ST_FAULT) { nak(seq, "FAULT"); return; }

    if (!strcmp(c, "PRE")) {
        /* PRE[,timeout_ms[,magnet 0|1]] */
        uint16_t tmo = 0, mag = 1;
        if (n > 3 || (n >= 2 && !arg_u16(f, 1, 0, 60000u, &tmo)) || (n == 3 && !arg_u16(f, 2, 0, 1, &mag))) {
            nak(seq, "ARG"); return;
        }
        if (state == ST_GRASP) { nak(seq, "STATE"); return; }
        pre_timeout = tmo;
        magnet_request = (uint8_t)mag;
        enter(ST_PRE);
        ack_begin(seq, c); out_end(); return;
    }
    if (!strcmp(c, "GRASP") && n == 1) {
        if (state != ST_PRE && state != ST_IDLE) { nak(seq, "STATE"); return; }
        enter(ST_GRASP); ack_begin(seq, c); out_end(); return;
    }
    if (!strcmp(c, "REL") && n == 1) { enter(ST_REL); ack_begin(seq, c); out_end(); return; }
    if (!strcmp(c, "IDLE") && n == 1) { enter(ST_IDLE); ack_begin(seq, c); out_end(); return; }
    if (!strcmp(c, "POS")) {
        if (n != 2 || !arg_u16(f, 1, POT_CLOSED, POT_OPEN, &a)) { nak(seq, "ARG"); return; }
        if (state != ST_IDLE) { nak(seq, "STATE"); return; }
        target = a; flags &= (uint8_t)~FLAG_STALL; drive_since = now_ms();
        ack_begin(seq, c); out_end(); return;
    }
    if (!strcmp(c, "MAG")) {
        if (n != 2 || !arg_u16(f, 1, 0, 1, &a)) { nak(seq, "ARG"); return; }
        if (state != ST_PRE) { nak(seq, "STATE"); return; }
        magnet_request = (uint8_t)a; ack_begin(seq, c); out_end(); return;
    }
    if (!strcmp(c, "THR")) {
        if (n != 2 || !arg_u16(f, 1, 1, 1023, &a)) { nak(seq, "ARG"); return; }
        threshold = a; ack_begin(seq, c); out_end(); return;
    }
    if (!strcmp(c, "CFG")) {
        if (n != 3) { nak(seq, "ARG"); return; }
        const char *k = f->field[1];
        if (!strcmp(k, "HB") && arg_u16(f, 2, HB_MIN_MS, HB_MAX_MS, &b)) hb_ms = b;
        else if (!strcmp(k, "DUTY") && arg_u16(f, 2, DUTY_MIN_MS, DUTY_MAX_MS, &b)) duty_ms = b;
        else if (!strcmp(k, "TEL") && arg_u16(f, 2, 0, 1000, &b) && (b == 0 || b >= 10)) tel_ms = b;
        else { nak(seq, "ARG"); return; }
        ack_begin(seq, c); out_end(); return;
    }
    nak(seq, "CMD");
}

static char line[LINK_MAX_LINE + 1];
static uint8_t line_len;
static uint8_t line_over;

static void on_line(void)
{
    struct link_frame f;
    line[line_len] = '\0';
    if (line_over) { nak(0, "LEN"); return; }
    if (line_len == 0) return;
    switch (link_parse(line, &f)) {
    case LINK_OK: command(&f); break;
    case LINK_ERR_CK: nak(0, "CK"); break;
    case LINK_ERR_SEQ_FMT: nak(0, "SEQ"); break;
    default: nak(0, "FMT"); break;
    }
}

static void poll_rx(void)
{
    while (rx_tail != rx_head) {
        uint8_t c = rx_buf[rx_tail];
        rx_tail = (uint8_t)((rx_tail + 1u) % RX_SIZE);
        if (c == '\n') { on_line(); line_len = 0; line_over = 0; continue; }
        if (c == '$' && line_len) { line_len = 0; line_over = 0; } /* a new frame: the broken one before it is dropped */
        if (line_len < LINK_MAX_LINE) line[line_len++] = (char)c; else line_over = 1;
    }
}

int main(void)
{
    uint8_t reset_cause = MCUSR;
    MCUSR = 0;
    wdt_disable();

    MOTOR_DDR |= (1 << MOTOR_EXTEND) | (1 << MOTOR_RETRACT);
    MAGNET_DDR |= (1 << MAGNET_PIN) | (1 << LED_PIN);
    drive(0);
    set_magnet(0);

    UBRR0 = BAUD_UBRR;
    UCSR0A = (1 << U2X0);
    UCSR0B = (1 << RXEN0) | (1 << TXEN0) | (1 << RXCIE0);
    UCSR0C = (1 << UCSZ01) | (1 << UCSZ00); /* 8N1 */

    TCCR0A = (1 << WGM01);              /* CTC */
    TCCR0B = (1 << CS01) | (1 << CS00); /* /64: 250 kHz */
    OCR0A = 249;                        /* 1 kHz */
    TIMSK0 = (1 << OCIE0A);

    ADCSRA = (1 << ADEN) | (1 << ADPS2) | (1 << ADPS1) | (1 << ADPS0); /* /128: 125 kHz */

    set_sleep_mode(SLEEP_MODE_IDLE); /* the timers, the UART and the watchdog keep running */
    sei();
    wdt_enable(WDTO_250MS);
    pos = adc_read(ADC_POT);
    target = pos;
    event("BOOT", reset_cause);

    uint32_t done = now_ms();
    for (;;) {
        wdt_reset();
        poll_rx();
        uint32_t t = now_ms();
        if (t == done) {
            /* idle until the next interrupt (the 1 ms tick or a byte): sei; sleep runs no interrupt in between */
            cli();
            if (rx_tail == rx_head && g_ms == done) {
                sleep_enable();
                sei();
                sleep_cpu();
                sleep_disable();
            }
            sei();
            continue;
        }
        done = t;
        control(t);
        if (tel_ms && (uint32_t)(t - last_tel) >= tel_ms) {
            last_tel = t;
            out_begin(); out_str("T,"); out_u32(t); out_sep(); status_fields(); out_end();
        }
    }
}
