/* What `primo bench --characters N --outputs local` measures, through the C API: a ring of N
 * characters stepped for 300 frames at 60 Hz, every joint's local transforms written after
 * each step; character-frames per second on one thread, then on all cores.
 *
 *   make -C examples/c bench CHARACTERS=10000 */
#define _POSIX_C_SOURCE 199309L
#include <stdio.h>
#include <stdlib.h>
#include <time.h>

#include "primo.h"

static double now_secs(void) {
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

static int fail(const char *what) {
    char message[1024] = "";
    primo_last_error(message, sizeof message);
    fprintf(stderr, "%s: %s\n", what, message);
    return 1;
}

/* Character-frames per second, or a negative value on failure. */
static double run(const PrimoModel *model, size_t characters, int frames, bool parallel) {
    PrimoCrowdParams params;
    primo_crowd_params_default(&params);
    params.characters = characters;
    params.graph = "ring";
    params.k = 0.1; /* primo bench's 0.4 / lambda_max of a ring */
    PrimoCrowd *crowd = NULL;
    if (primo_crowd_new(&model, 1, &params, &crowd) != PRIMO_STATUS_OK) return -1.0;
    primo_crowd_set_parallel(crowd, parallel);
    size_t floats = PRIMO_TRANSFORM_FLOATS * primo_crowd_joint_start(crowd, primo_crowd_len(crowd));
    float *locals = malloc(floats * sizeof *locals);
    double start = now_secs(), rate = -1.0;
    int frame = 0;
    for (; frame < frames; frame++) {
        if (primo_crowd_step(crowd, 1.0 / 60.0) != PRIMO_STATUS_OK) break;
        if (primo_crowd_local_transforms(crowd, locals, floats) != PRIMO_STATUS_OK) break;
    }
    if (frame == frames) rate = (double)frames * (double)characters / (now_secs() - start);
    free(locals);
    primo_crowd_free(crowd);
    return rate;
}

int main(int argc, char **argv) {
    if (argc < 2) {
        fprintf(stderr, "usage: %s MODEL [CHARACTERS]\n", argv[0]);
        return 2;
    }
    size_t characters = argc > 2 ? (size_t)strtoul(argv[2], NULL, 10) : 10000;
    PrimoModel *model = NULL;
    if (primo_model_load(argv[1], &model) != PRIMO_STATUS_OK) return fail("loading the model");
    double single = run(model, characters, 300, false);
    double parallel = single < 0 ? -1.0 : run(model, characters, 300, true);
    primo_model_free(model);
    if (parallel < 0) return fail("stepping");
    printf("C API: %zu characters, 300 frames, local transforms after each step: %.0f "
           "character-frames/s on one thread, %.0f on all cores\n",
           characters, single, parallel);
    return 0;
}
