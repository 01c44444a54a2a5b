? [a, b]
: 1
{x: 1}: 2
~: 3
foo: 4
foo: 5
