# curriculum: added by its issue
