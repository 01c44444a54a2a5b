a: &x [1, 2, *x]
b: !!binary aGVsbG8=
c: !custom 1
d: .inf
e: .nan
f: 0x1F
g: 1e400
