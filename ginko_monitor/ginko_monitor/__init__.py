"""Simple and reactive plan monitors and the random-wander explorer of GINKO."""
