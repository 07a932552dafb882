namespace autotour {}
