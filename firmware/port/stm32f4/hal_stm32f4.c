/* hal_stm32f4.c: hal.h on the STM32F405/407 board (board.h has the pin map). Register level, polled once per
 * tick from the control loop: no interrupts besides SysTick, so the tick's timing is the loop's alone. */
#include <math.h>
#include "ricochet/hal.h"
#include "robot_params.h"
#include "board.h"
#include "hal_stm32f4.h"
#include "stm32f4_regs.h"

#define TWO_PI_F 6.28318530718f
#define G_F ((float)RC_ROBOT_G)
#define TAU_MAX_F ((float)RC_ROBOT_TAU_MAX)
#define SPI_WAIT 2000u
#define TX_QUEUE 32u  /* frames waiting for an empty bxCAN mailbox */

typedef struct {
    float period;
    float q, dq;               /* shoulder, from the encoder */
    uint16_t enc_last;
    int32_t enc_count;         /* unwrapped counts */
    float phi, dphi;           /* link a, from the IMU */
    float acc[2];              /* the IMU's accelerometer, link a's frame */
    bool imu_ok;
    uint32_t pwm_arr;
    rc_can_frame_t txq[TX_QUEUE];
    uint8_t txq_head, txq_n;
} hal_state_t;

static hal_state_t hs;

/* ---- GPIO ---- */
static void gpio_mode(uint32_t port, unsigned pin, uint32_t mode, uint32_t af)
{
    GPIO_MODER(port) = (GPIO_MODER(port) & ~(3u << (2 * pin))) | (mode << (2 * pin));
    GPIO_OSPEEDR(port) |= 2u << (2 * pin);
    if (pin < 8)
        GPIO_AFRL(port) = (GPIO_AFRL(port) & ~(0xFu << (4 * pin))) | (af << (4 * pin));
    else
        GPIO_AFRH(port) = (GPIO_AFRH(port) & ~(0xFu << (4 * (pin - 8)))) | (af << (4 * (pin - 8)));
}
enum { MODE_IN = 0, MODE_OUT = 1, MODE_AF = 2 };

static void gpio_put(uint32_t port, unsigned pin, bool on)
{
    GPIO_BSRR(port) = on ? (1u << pin) : (1u << (pin + 16));
}

static bool gpio_get(uint32_t port, unsigned pin)
{
    return (GPIO_IDR(port) >> pin) & 1u;
}

/* ---- IMU on SPI1 (MPU-6000-class register map) ---- */
static bool spi_xfer(uint8_t tx, uint8_t *rx)
{
    uint32_t n = 0;
    while (!(SPI_SR & (1u << 1)))  /* TXE */
        if (++n > SPI_WAIT) return false;
    SPI_DR = tx;
    n = 0;
    while (!(SPI_SR & 1u))         /* RXNE */
        if (++n > SPI_WAIT) return false;
    *rx = (uint8_t)SPI_DR;
    return true;
}

static bool imu_rw(uint8_t reg, const uint8_t *tx, uint8_t *rx, unsigned n)
{
    uint8_t dummy;
    bool ok = true;
    gpio_put(GPIOA_BASE, 4, false);
    ok = ok && spi_xfer(reg, &dummy);
    for (unsigned i = 0; ok && i < n; i++)
        ok = spi_xfer(tx ? tx[i] : 0u, rx ? &rx[i] : &dummy);
    gpio_put(GPIOA_BASE, 4, true);
    return ok;
}

static bool imu_init(void)
{
    uint8_t who = 0;
    const uint8_t pwr = 0x01u, gyro = 0x18u, accel = 0x10u;  /* PLL clock; +-2000 deg/s; +-8 g */
    bool ok = imu_rw(0x6Bu, &pwr, NULL, 1) && imu_rw(0x1Bu, &gyro, NULL, 1) && imu_rw(0x1Cu, &accel, NULL, 1);
    ok = ok && imu_rw(0x80u | 0x75u, NULL, &who, 1);
    return ok && who == 0x68u;
}

static int16_t be16(const uint8_t *p)
{
    return (int16_t)(((uint16_t)p[0] << 8) | p[1]);
}

/* Absolute angle of link a: the gyro integrated, pulled slowly towards the accelerometer's gravity direction
 * while the specific force is close to 1 g (at rest or slow swing; never in ballistic flight, where it reads ~0). */
static bool imu_update(void)
{
    uint8_t raw[14];
    if (!imu_rw(0x80u | 0x3Bu, NULL, raw, 14))
        return false;
    const float fx = (float)be16(raw + 0) * BOARD_ACCEL_G_PER_LSB * G_F;  /* along link a, gripper -> shoulder */
    const float fy = (float)be16(raw + 2) * BOARD_ACCEL_G_PER_LSB * G_F;
    const float wz = (float)be16(raw + 12) * BOARD_GYRO_RAD_S_PER_LSB;
    hs.dphi = wz;
    hs.acc[0] = fx;
    hs.acc[1] = fy;
    hs.phi += wz * hs.period;
    const float fnorm = sqrtf(fx * fx + fy * fy);
    if (fabsf(fnorm - G_F) < 0.05f * G_F && fabsf(wz) < 0.5f) {
        const float phi_acc = atan2f(fy, -fx);
        float e = phi_acc - hs.phi;
        e -= TWO_PI_F * floorf(e / TWO_PI_F + 0.5f);     /* shortest way round */
        hs.phi += e * (hs.period / 2.0f);               /* 2 s time constant */
    }
    return true;
}

/* ---- shoulder encoder on TIM3 ---- */
static void encoder_update(void)
{
    const uint16_t cnt = (uint16_t)TIM_CNT(TIM3_BASE);
    hs.enc_count += (int16_t)(uint16_t)(cnt - hs.enc_last);  /* 16-bit wrap-safe difference */
    hs.enc_last = cnt;
    const float q = (float)hs.enc_count * (TWO_PI_F / BOARD_ENCODER_COUNTS_PER_REV);
    const float rate = (q - hs.q) / hs.period;
    hs.dq += (rate - hs.dq) * (hs.period / (hs.period + 2e-3f));  /* 2 ms low-pass on the difference */
    hs.q = q;
}

/* ---- bxCAN1 ---- */
static bool can_init(void)
{
    CAN_MCR = (1u << 0) | (1u << 2) | (1u << 6);  /* INRQ, TXFP (send in request order), ABOM */
    uint32_t n = 0;
    while (!(CAN_MSR & 1u))                       /* INAK */
        if (++n > 100000u) return false;
    const uint32_t tq = 14u, brp = BOARD_APB1_HZ / (BOARD_CAN_BITRATE * tq);  /* 1 + 11 + 2 tq: 86 % sample */
    CAN_BTR = (brp - 1u) | ((11u - 1u) << 16) | ((2u - 1u) << 20) | ((1u - 1u) << 24);
    CAN_FMR |= 1u;                                /* filter init: bank 0, 32-bit mask 0 = accept all, FIFO0 */
    CAN_FA1R &= ~1u;
    CAN_FS1R |= 1u;
    CAN_FM1R &= ~1u;
    CAN_FFA1R &= ~1u;
    CAN_F0R1 = 0u;
    CAN_F0R2 = 0u;
    CAN_FA1R |= 1u;
    CAN_FMR &= ~1u;
    CAN_MCR &= ~1u;                               /* leave init mode */
    n = 0;
    while (CAN_MSR & 1u)
        if (++n > 100000u) return false;
    return true;
}

static void can_read(rc_inputs_t *in)
{
    in->n_rx = 0;
    while ((CAN_RF0R & 3u) != 0u && in->n_rx < RC_CAN_RX_MAX) {
        rc_can_frame_t *f = &in->rx[in->n_rx++];
        const uint32_t rir = CAN_RI0R, lo = CAN_RDL0R, hi = CAN_RDH0R;
        f->extended = (rir >> 2) & 1u;
        f->id = f->extended ? (rir >> 3) : (rir >> 21);
        f->dlc = (uint8_t)(CAN_RDT0R & 0xFu);
        if (f->dlc > 8u) f->dlc = 8u;
        for (int i = 0; i < 4; i++) {
            f->data[i] = (uint8_t)(lo >> (8 * i));
            f->data[4 + i] = (uint8_t)(hi >> (8 * i));
        }
        CAN_RF0R |= (1u << 5);                    /* RFOM0: release the FIFO slot */
    }
}

static bool can_send_now(const rc_can_frame_t *f)
{
    const uint32_t tsr = CAN_TSR;
    int mb = (tsr & (1u << 26)) ? 0 : (tsr & (1u << 27)) ? 1 : (tsr & (1u << 28)) ? 2 : -1;
    if (mb < 0)
        return false;
    uint32_t lo = 0, hi = 0;
    for (int i = 0; i < 4; i++) {
        lo |= (uint32_t)f->data[i] << (8 * i);
        hi |= (uint32_t)f->data[4 + i] << (8 * i);
    }
    CAN_TDTR(mb) = f->dlc & 0xFu;
    CAN_TDLR(mb) = lo;
    CAN_TDHR(mb) = hi;
    CAN_TIR(mb) = (f->extended ? ((f->id << 3) | (1u << 2)) : (f->id << 21)) | 1u;  /* TXRQ */
    return true;
}

/* Frames go out in order; those that find no empty mailbox wait in the queue for the next tick. */
static void can_write(const rc_outputs_t *out)
{
    for (unsigned i = 0; i < out->n_tx && i < RC_CAN_TX_MAX; i++) {
        if (hs.txq_n == TX_QUEUE) {               /* full: the oldest frame is dropped */
            hs.txq_head = (uint8_t)((hs.txq_head + 1u) % TX_QUEUE);
            hs.txq_n--;
        }
        hs.txq[(hs.txq_head + hs.txq_n) % TX_QUEUE] = out->tx[i];
        hs.txq_n++;
    }
    while (hs.txq_n > 0 && can_send_now(&hs.txq[hs.txq_head])) {
        hs.txq_head = (uint8_t)((hs.txq_head + 1u) % TX_QUEUE);
        hs.txq_n--;
    }
}

/* ---- torque PWM on TIM1 ---- */
static void torque_write(float tau)
{
    if (!isfinite(tau)) tau = 0.0f;
    float duty = fabsf(tau) / TAU_MAX_F;
    if (duty > 1.0f) duty = 1.0f;
    gpio_put(GPIOA_BASE, 9, tau < 0.0f);
    TIM_CCR1(TIM1_BASE) = (uint32_t)(duty * (float)hs.pwm_arr + 0.5f);
}

bool board_hal_init(float period)
{
    hs = (hal_state_t){0};
    hs.period = period;
    RCC_AHB1ENR |= 0x7u;                          /* GPIOA, B, C */
    RCC_APB1ENR |= (1u << 1) | (1u << 25);        /* TIM3, CAN1 */
    RCC_APB2ENR |= (1u << 0) | (1u << 12);        /* TIM1, SPI1 */

    gpio_mode(GPIOB_BASE, 8, MODE_AF, 9);         /* CAN1 RX/TX */
    gpio_mode(GPIOB_BASE, 9, MODE_AF, 9);
    gpio_mode(GPIOA_BASE, 8, MODE_AF, 1);         /* TIM1 CH1 */
    gpio_mode(GPIOA_BASE, 9, MODE_OUT, 0);        /* motor direction */
    gpio_mode(GPIOA_BASE, 10, MODE_OUT, 0);       /* motor driver enable */
    gpio_mode(GPIOB_BASE, 4, MODE_AF, 2);         /* TIM3 CH1/CH2 encoder */
    gpio_mode(GPIOB_BASE, 5, MODE_AF, 2);
    gpio_mode(GPIOA_BASE, 5, MODE_AF, 5);         /* SPI1 */
    gpio_mode(GPIOA_BASE, 6, MODE_AF, 5);
    gpio_mode(GPIOA_BASE, 7, MODE_AF, 5);
    gpio_mode(GPIOA_BASE, 4, MODE_OUT, 0);        /* IMU chip select */
    gpio_put(GPIOA_BASE, 4, true);
    /* grippers: closed at power-up (the robot is hung on a bar by hand), inputs pulled down */
    gpio_put(GPIOC_BASE, 0, true);
    gpio_put(GPIOC_BASE, 1, true);
    gpio_mode(GPIOC_BASE, 0, MODE_OUT, 0);
    gpio_mode(GPIOC_BASE, 1, MODE_OUT, 0);
    for (unsigned p = 2; p <= 5; p++) {
        gpio_mode(GPIOC_BASE, p, MODE_IN, 0);
        GPIO_PUPDR(GPIOC_BASE) = (GPIO_PUPDR(GPIOC_BASE) & ~(3u << (2 * p))) | (2u << (2 * p));
    }

    /* TIM1: edge-aligned PWM mode 1 on CH1, main output enabled */
    hs.pwm_arr = BOARD_APB2_TIMER_HZ / BOARD_PWM_HZ - 1u;
    TIM_PSC(TIM1_BASE) = 0u;
    TIM_ARR(TIM1_BASE) = hs.pwm_arr;
    TIM_CCR1(TIM1_BASE) = 0u;
    TIM_CCMR1(TIM1_BASE) = (6u << 4) | (1u << 3);  /* OC1M = PWM1, OC1PE */
    TIM_CCER(TIM1_BASE) = 1u;                       /* CC1E */
    TIM_BDTR(TIM1_BASE) = 1u << 15;                 /* MOE */
    TIM_EGR(TIM1_BASE) = 1u;
    TIM_CR1(TIM1_BASE) = 1u;

    /* TIM3: encoder mode 3 (count on both inputs' edges) */
    TIM_ARR(TIM3_BASE) = 0xFFFFu;
    TIM_CCMR1(TIM3_BASE) = (1u << 0) | (1u << 8);   /* CC1S = TI1, CC2S = TI2 */
    TIM_SMCR(TIM3_BASE) = 3u;
    TIM_CR1(TIM3_BASE) = 1u;
    hs.enc_last = (uint16_t)TIM_CNT(TIM3_BASE);

    /* SPI1: master, fPCLK/64 (~1.3 MHz, within the IMU's 1 MHz register-write limit at 84 MHz / 64), mode 3 */
    SPI_CR1 = (1u << 2) | (5u << 3) | (1u << 1) | (1u << 0) | (1u << 9) | (1u << 8) | (1u << 6);
    hs.imu_ok = imu_init();

    const bool can_ok = can_init();
    gpio_put(GPIOA_BASE, 10, true);               /* torque driver on, at zero duty */
    return hs.imu_ok && can_ok;
}

void rc_hal_read(rc_inputs_t *in)
{
    encoder_update();
    const bool imu = hs.imu_ok && imu_update();
    in->phi_a = hs.phi;
    in->dphi_a = hs.dphi;
    in->q = hs.q;
    in->dq = hs.dq;
    in->acc_a[0] = hs.acc[0];
    in->acc_a[1] = hs.acc[1];
    in->acc_ok = imu;
    in->grip_closed[RC_GRIP_A] = gpio_get(GPIOC_BASE, 2);
    in->grip_closed[RC_GRIP_B] = gpio_get(GPIOC_BASE, 3);
    in->grip_on_bar[RC_GRIP_A] = gpio_get(GPIOC_BASE, 4);
    in->grip_on_bar[RC_GRIP_B] = gpio_get(GPIOC_BASE, 5);
    in->sensors_ok = imu;
    can_read(in);
}

void rc_hal_write(const rc_outputs_t *out)
{
    torque_write(out->tau);
    gpio_put(GPIOC_BASE, 0, out->grip_close[RC_GRIP_A]);
    gpio_put(GPIOC_BASE, 1, out->grip_close[RC_GRIP_B]);
    can_write(out);
}
