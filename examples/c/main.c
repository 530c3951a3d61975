/* primo from C: load a model, step a crowd of 1000 characters for 10 s at 60 Hz, and print
 * the head's world position of character 0 once a second ("t x y z", metres).
 *
 *   make -C examples/c run MODEL=data/sample_walk.primo.json
 *   ./example MODEL [CHARACTERS] [SECONDS]
 *
 * Every frame it also writes every character's local transforms (what a skinned mesh is
 * driven from), as an engine would. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "primo.h"

/* Print primo's last error and leave. */
static int fail(const char *what) {
    char message[1024] = "";
    primo_last_error(message, sizeof message);
    fprintf(stderr, "%s: %s\n", what, message);
    return 1;
}

/* The head: a joint named Head, else the joint highest in the bind pose. */
static size_t head_joint(const PrimoModel *model) {
    size_t joint;
    if (primo_model_find_joint(model, "Head", &joint) == PRIMO_STATUS_OK) return joint;
    size_t n = primo_model_joint_count(model), best = 0;
    int32_t *parents = malloc(n * sizeof *parents);
    float *bind = malloc(n * PRIMO_TRANSFORM_FLOATS * sizeof *bind);
    double *height = malloc(n * sizeof *height);
    primo_model_joint_parents(model, parents, n);
    primo_model_bind_transforms(model, bind, n * PRIMO_TRANSFORM_FLOATS);
    for (size_t j = 0; j < n; j++) {
        height[j] = bind[PRIMO_TRANSFORM_FLOATS * j + 1] + (parents[j] >= 0 ? height[parents[j]] : 0.0);
        if (height[j] > height[best]) best = j;
    }
    free(parents);
    free(bind);
    free(height);
    return best;
}

int main(int argc, char **argv) {
    if (argc < 2) {
        fprintf(stderr, "usage: %s MODEL [CHARACTERS] [SECONDS]\n", argv[0]);
        return 2;
    }
    if (primo_api_version() != PRIMO_API_VERSION) {
        fprintf(stderr, "libprimo implements API %u, this program was built for %u\n",
                primo_api_version(), PRIMO_API_VERSION);
        return 1;
    }
    size_t characters = argc > 2 ? (size_t)strtoul(argv[2], NULL, 10) : 1000;
    int seconds = argc > 3 ? atoi(argv[3]) : 10;

    PrimoModel *model = NULL;
    if (primo_model_load(argv[1], &model) != PRIMO_STATUS_OK) return fail("loading the model");
    size_t head = head_joint(model);

    PrimoCrowdParams params;
    primo_crowd_params_default(&params);
    params.characters = characters;
    params.k = 10.0 / (double)characters; /* ten times the all-to-all synchrony bound */
    params.formation = PRIMO_FORMATION_GRID;
    params.spacing_m = 1.5;
    PrimoCrowd *crowd = NULL;
    const PrimoModel *models[] = {model};
    if (primo_crowd_new(models, 1, &params, &crowd) != PRIMO_STATUS_OK) {
        primo_model_free(model);
        return fail("building the crowd");
    }
    primo_model_free(model); /* the crowd keeps what it needs */

    size_t joints = primo_crowd_joint_start(crowd, primo_crowd_len(crowd));
    float *locals = malloc(joints * PRIMO_TRANSFORM_FLOATS * sizeof *locals);
    float *matrices = malloc(joints * PRIMO_MATRIX_FLOATS * sizeof *matrices);
    int status = 0;
    const int fps = 60;
    for (int frame = 1; frame <= seconds * fps; frame++) {
        if (primo_crowd_step(crowd, 1.0 / fps) != PRIMO_STATUS_OK) {
            status = fail("stepping");
            break;
        }
        if (primo_crowd_local_transforms(crowd, locals, joints * PRIMO_TRANSFORM_FLOATS) != PRIMO_STATUS_OK) {
            status = fail("local transforms");
            break;
        }
        if (frame % fps == 0) {
            if (primo_crowd_model_matrices(crowd, matrices, joints * PRIMO_MATRIX_FLOATS) != PRIMO_STATUS_OK) {
                status = fail("model matrices");
                break;
            }
            const float *m = matrices + PRIMO_MATRIX_FLOATS * (primo_crowd_joint_start(crowd, 0) + head);
            printf("%.6f %.6f %.6f %.6f\n", primo_crowd_time_secs(crowd), m[12], m[13], m[14]);
        }
    }
    free(locals);
    free(matrices);
    primo_crowd_free(crowd);
    return status;
}
