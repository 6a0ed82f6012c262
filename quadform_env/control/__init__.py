"""Control layer: the follower graph, formation slots, gains, the leader's law (21), the
consensus laws (9), (10) and their stability certificate. Depends only on physics."""
