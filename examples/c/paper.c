/* The paper's flight (section 6, scenarios/paper.toml) through the uav-erg C API, on
 * the ideal plant: at rest at the origin, reference r = (0, 80, 0) m, phi = 180 deg,
 * 60 s at the design's sample period (1 ms).
 *
 * The design comes from the ground station, either as the struct initializer of
 *     uav-erg design scenarios/paper.toml --emit c --out design.h
 * (compiled in) or, with a file argument, as the blob of
 *     uav-erg design scenarios/paper.toml --emit bin --out paper.design.bin
 *
 * Build (after `cargo build --release -p uav-erg-capi`):
 *     cc -std=c11 -O2 -I capi/include -I DIR_OF_design.h examples/c/paper.c \
 *        target/release/libuav_erg_capi.a -lpthread -ldl -lm -o paper
 *     ./paper [paper.design.bin]
 *
 * It prints the FNV-1a digest of every sample's bits (state, thrust, torque, applied
 * reference, Delta_w), the number of samples and the final state; capi/tests/c_example.rs
 * checks that the digest is the Rust flight's (uav_erg::sim::fly), bit for bit.
 */
#include <inttypes.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "uav_erg.h"
#include "design.h"

static uint64_t fnv = 0xcbf29ce484222325ULL;

static void digest(double x) {
    uint64_t bits;
    memcpy(&bits, &x, sizeof bits);
    for (int i = 0; i < 8; i++) {
        fnv ^= (bits >> (8 * i)) & 0xff;
        fnv *= 0x00000100000001b3ULL;
    }
}

static int fail(const char *what, UavErgStatus s) {
    char msg[512];
    uav_erg_last_error_message(msg, sizeof msg);
    fprintf(stderr, "%s: status %d: %s\n", what, (int)s, msg);
    return 1;
}

static int read_blob(const char *path, uint8_t *buf, size_t cap, size_t *len) {
    FILE *f = fopen(path, "rb");
    if (!f) {
        perror(path);
        return 1;
    }
    *len = fread(buf, 1, cap, f);
    fclose(f);
    return 0;
}

int main(int argc, char **argv) {
    const UavErgState x0 = {{0, 0, 0}, {0, 0, 0}, {1, 0, 0, 0}, {0, 0, 0}};
    UavErgGovernor *gov = NULL;
    UavErgStatus s;
    if (argc > 1) {
        static uint8_t blob[2 * UAV_ERG_BLOB_LEN];
        size_t len = 0;
        if (read_blob(argv[1], blob, sizeof blob, &len)) return 1;
        s = uav_erg_governor_new_from_blob(blob, len, &x0, &gov);
    } else {
        s = uav_erg_governor_new_from_data(&UAV_ERG_DESIGN, &x0, &gov);
    }
    if (s != UAV_ERG_STATUS_OK) return fail("create the governor", s);

    UavErgPlant *plant = NULL;
    s = uav_erg_plant_new(gov, &x0, 1e-3, &plant);
    if (s != UAV_ERG_STATUS_OK) return fail("create the plant", s);

    const double dt = uav_erg_governor_sample_period(gov);
    const double pi = 3.14159265358979323846; /* the double nearest pi, Rust's PI */
    const UavErgReference ref = {{0.0, 80.0, 0.0}, 180.0 * (pi / 180.0)}; /* as Rust's to_radians */
    const uint64_t n = (uint64_t)(60.0 / dt + 0.5);
    UavErgState x;
    UavErgStepOutput out;
    for (uint64_t k = 0; k <= n; k++) {
        if ((s = uav_erg_plant_state(plant, &x)) != UAV_ERG_STATUS_OK) return fail("state", s);
        if ((s = uav_erg_governor_step(gov, &x, &ref, &out)) != UAV_ERG_STATUS_OK) return fail("step", s);
        const double words[22] = {
            x.p[0], x.p[1], x.p[2], x.v[0], x.v[1], x.v[2], x.q[0], x.q[1], x.q[2], x.q[3],
            x.omega[0], x.omega[1], x.omega[2], out.thrust, out.torque[0], out.torque[1],
            out.torque[2], out.w[0], out.w[1], out.w[2], out.theta, out.delta_w};
        for (int i = 0; i < 22; i++) digest(words[i]);
        if (k < n && (s = uav_erg_plant_advance(plant, out.thrust, out.torque, dt)) != UAV_ERG_STATUS_OK)
            return fail("advance", s);
    }
    printf("digest %016" PRIx64 "\nsamples %" PRIu64 "\nfinal %.17g %.17g %.17g\n", fnv, n + 1,
           x.p[0], x.p[1], x.p[2]);

    /* errors are codes with a message, never a crash */
    UavErgState bad = x0;
    bad.q[0] = NAN;
    s = uav_erg_governor_step(gov, &bad, &ref, &out);
    char msg[256];
    uav_erg_last_error_message(msg, sizeof msg);
    printf("bad state -> status %d: %s\n", (int)s, msg);

    uav_erg_plant_free(plant);
    uav_erg_governor_free(gov);
    return 0;
}
