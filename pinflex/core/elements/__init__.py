"""Link elements: two-node beams, exact continuous members, super-element checks."""
