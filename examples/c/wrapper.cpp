// primo.hpp, the header-only C++ wrapper: the C example's first second in C++, a character
// added and one removed, and an error thrown with primo's message.
//
//   make -C examples/c wrapper     (or: c++ -std=c++17 -I crates/primo-capi/include
//       examples/c/wrapper.cpp target/release/libprimo_capi.a -lpthread -ldl -lm -o wrapper)
//   ./wrapper data/sample_walk.primo.json
#include <cstdio>
#include <vector>

#include "primo.hpp"

int main(int argc, char **argv) {
    if (argc < 2) {
        std::fprintf(stderr, "usage: %s MODEL\n", argv[0]);
        return 2;
    }
    try {
        primo::Model model(argv[1]);
        size_t head = model.find_joint("Head");
        primo::CrowdParams params;
        params.characters = 1000;
        params.k = 10.0 / 1000.0;
        params.formation = PRIMO_FORMATION_GRID;
        params.spacing_m = 1.5;
        primo::Crowd crowd({&model}, params);
        std::vector<float> locals(crowd.local_transform_floats());
        std::vector<float> matrices(crowd.model_matrix_floats());
        for (int frame = 1; frame <= 60; frame++) {
            crowd.step(1.0 / 60.0);
            crowd.local_transforms(locals);
        }
        crowd.model_matrices(matrices);
        const float *m = &matrices[16 * (crowd.joint_start(0) + head)];
        std::printf("%.6f %.6f %.6f %.6f\n", crowd.time_secs(), m[12], m[13], m[14]);
        // Characters come and go: one joins at (0, -3) m, the first leaves; handles hold.
        PrimoCharacterDesc desc = primo::Crowd::character_desc();
        desc.z_m = -3.0;
        uint64_t joined = crowd.add_character(desc);
        desc.z_m = -6.0;
        std::vector<PrimoCharacterDesc> pair(2, desc);
        pair[1].x_m = 3.0;
        std::vector<uint64_t> two = crowd.add_characters(pair);
        crowd.remove_character(two[0]);
        crowd.remove_character(two[1]);
        uint64_t second = crowd.character_id(1);
        crowd.remove_character(crowd.character_id(0));
        crowd.step(1.0 / 60.0);
        std::printf("characters %zu, joined at %zu, second at %zu\n", crowd.size(),
                    crowd.index_of(joined), crowd.index_of(second));
        try {
            crowd.set_cadence(0, 10.0);
            return 1;
        } catch (const primo::Error &e) {
            std::printf("refused: %s (status %d)\n", e.what(), static_cast<int>(e.status()));
        }
    } catch (const primo::Error &e) {
        std::fprintf(stderr, "primo: %s\n", e.what());
        return 1;
    }
    return 0;
}
