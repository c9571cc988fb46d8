// render.precision = f64: the lighting arithmetic in doubles (needs shader-f64).  SPIR-V's
// GLSL.std.450 has no 64-bit pow, so the two powers (shininess, spot exponent) run in f32.
alias real = f64;
const REAL_TINY: real = 1e-300;

fn real_pow(x: real, e: real) -> real {
    return real(pow(f32(x), f32(e)));
}
