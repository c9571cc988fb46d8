// render.precision = f32: the lighting arithmetic in 32-bit floats.
alias real = f32;
const REAL_TINY: real = 1e-30;

fn real_pow(x: real, e: real) -> real {
    return pow(x, e);
}
