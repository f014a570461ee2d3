# learners: added by its issue
