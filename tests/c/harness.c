/* Test harness for an exported controller (tests/deploy.rs): reads records of
 * 17 floats (meas[12], ref[4], dt) from stdin, answers each with 8 floats
 * (u[4], omega_cmd[4]) on stdout, flushed, so that it can run in lockstep
 * with a plant. With an argument: first qt_load the parameter file it names
 * (QT_PARAMS_LEN floats, then the version and checksum as uint32) and print
 * qt_load's result on stderr. */
#include <stdio.h>
#include <stdint.h>
#include "quadtune_controller.h"

int main(int argc, char **argv) {
    qt_state s;
    float rec[17], out[8];
    if (argc > 1) {
        float p[QT_PARAMS_LEN];
        uint32_t vc[2];
        FILE *f = fopen(argv[1], "rb");
        if (!f || fread(p, sizeof(float), QT_PARAMS_LEN, f) != QT_PARAMS_LEN
            || fread(vc, sizeof(uint32_t), 2, f) != 2) {
            fprintf(stderr, "cannot read %s\n", argv[1]);
            return 2;
        }
        fclose(f);
        fprintf(stderr, "qt_load %d\n", qt_load(p, QT_PARAMS_LEN, vc[0], vc[1]));
    }
    qt_init(&s);
    while (fread(rec, sizeof(float), 17, stdin) == 17) {
        qt_step(&s, rec, rec + 12, rec[16], out, out + 4);
        if (fwrite(out, sizeof(float), 8, stdout) != 8) return 1;
        fflush(stdout);
    }
    return 0;
}
