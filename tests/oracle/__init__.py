"""Test oracles: slow, plain implementations the tests check the product against."""
