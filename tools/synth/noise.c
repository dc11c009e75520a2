/* noise.c - ripwatch-synth's gradient noise: the 16 lattice gradients and the
 * seeded permutation (noise2 itself is inline in synth.h). */
#include "synth.h"

const float sy_grad[16][2] = {
    {0.98079f, 0.19509f},   {0.83147f, 0.55557f},   {0.55557f, 0.83147f},   {0.19509f, 0.98079f},
    {-0.19509f, 0.98079f},  {-0.55557f, 0.83147f},  {-0.83147f, 0.55557f},  {-0.98079f, 0.19509f},
    {-0.98079f, -0.19509f}, {-0.83147f, -0.55557f}, {-0.55557f, -0.83147f}, {-0.19509f, -0.98079f},
    {0.19509f, -0.98079f},  {0.55557f, -0.83147f},  {0.83147f, -0.55557f},  {0.98079f, -0.19509f},
};

void noise_init(sy_noise *n, uint64_t seed)
{
    uint64_t s = seed ^ 0x6E6F697365ull;
    for (int i = 0; i < 256; i++)
        n->perm[i] = (uint8_t)i;
    for (int i = 255; i > 0; i--) {
        int j = (int)(splitmix64(&s) % (uint64_t)(i + 1));
        uint8_t t = n->perm[i];
        n->perm[i] = n->perm[j];
        n->perm[j] = t;
    }
    for (int i = 0; i < 256; i++)
        n->perm[256 + i] = n->perm[i];
}
