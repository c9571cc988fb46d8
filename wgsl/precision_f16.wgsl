// render.precision = f16: the lighting arithmetic in half floats (needs shader-f16; the
// renderer puts `enable f16;` first).  Largest value 65504, about 3 decimal digits.
alias real = f16;
const REAL_TINY: real = 6.2e-5h;  // smallest normal f16 is 6.1e-5

fn real_pow(x: real, e: real) -> real {
    return pow(x, e);
}
