# metrics.csv is still written; nothing else.
backend: none
