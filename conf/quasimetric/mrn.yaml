# The quasimetric head; every other setting is the schema's default (quasinav/config/schema.py).
head: mrn
